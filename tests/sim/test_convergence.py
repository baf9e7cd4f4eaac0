"""R converges under refinement of the creases' elements (issue 3) once the vertices carry
the paper's holes.  (The faces' elements are a second refinement, at h_min = r/6: with
h_max = w/3 -> w/12 -> w/24 -> w/36 R = 65.7, 61.7, 58.3, 58.6 mm on this pattern, 2026-12-14;
tested through the ``--holes --resolution auto`` chain in tests/sim/test_cli.py.)

The line-hinge model has a singularity where frustrated creases meet; the paper's FEM cuts
holes of radius sqrt(2) S0 there (supplementary materials).  With them R settles when the
elements at the creases are a few times smaller than the hole (docs/sim.md, "Known limits";
benchmarks/sim_convergence.py).  A thick sheet (t = 0.3 mm: S0 = 0.9 mm, holes of 1.27 mm)
puts that regime within a few thousand DOFs.  Measured 2026-12-13 on N=3 l=12 w=10 t=0.3, half
model, h_max = w/3, h_min = r/1.5 ... r/9: with holes R = 62.69, 63.63, 64.16, 65.67, 65.70 mm,
without 50.13, 53.56, 54.92, 55.85, 56.68 mm (still rising by 1.5% per step at the finest);
at r/12 (the finest level of ``--holes --resolution auto``) 65.23 mm.
"""

from __future__ import annotations

import pytest

from accordion.pattern import Pattern
from sim.observables import measure_R
from sim.simulate import simulate

P = Pattern(N=3, l=12.0, w=10.0, t=0.3)


def _R(divisor: float, holes: bool) -> float:
    res = simulate(P, half=True, holes=holes, sizes=(P.hole_radius / divisor, P.w / 3.0), mirror_check=False)
    assert res.success
    return measure_R(res)[0].R


@pytest.fixture(scope="module")
def with_holes():
    return {d: _R(d, True) for d in (3.0, 6.0, 9.0)}


def test_R_converges_to_one_percent_with_holes(with_holes):
    # the criterion (1%) between the two finest levels, and the step r/6 -> r/9 moving R
    # less than the step r/3 -> r/6
    assert abs(with_holes[9.0] - with_holes[6.0]) < 0.01 * with_holes[9.0]
    assert abs(with_holes[9.0] - with_holes[6.0]) < abs(with_holes[6.0] - with_holes[3.0])


def test_without_holes_the_vertex_singularity_lowers_R(with_holes):
    # the same mesh without holes: the singular vertices hold R well below the converged
    # value (measured at h_min = r/6: 55.9 against 65.7 mm)
    assert _R(6.0, False) < 0.93 * with_holes[6.0]
