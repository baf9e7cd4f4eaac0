"""Mesh sequencing (sim.transfer, simulate(start=)): an equilibrium carried onto a finer mesh."""

import numpy as np
import pytest

from accordion.pattern import Pattern
from sim.boundary import rigid_constraints
from sim.mesh import accordion_mesh
from sim.observables import measure_R
from sim.simulate import simulate
from sim.transfer import _in_box, transfer_state

P = Pattern(N=3, l=12.0, w=10.0)


def _folded(X: np.ndarray, angle: float = 0.7) -> np.ndarray:
    """A piecewise-affine fold: the half x < 0 turned by ``angle`` about the central crease
    (the line x = z = 0), the half x > 0 left in place; affine on every face."""
    out = X.astype(float).copy()
    left = X[:, 0] < 0
    out[left, 0] = X[left, 0] * np.cos(angle)
    out[left, 2] = -X[left, 0] * np.sin(angle)
    return out


@pytest.mark.parametrize("holes", [False, True])
def test_a_map_affine_on_every_face_is_carried_exactly(holes):
    # the interpolation is linear within each face: an affine map per face reaches the finer
    # mesh exactly, holes or not, including the finer holes' rim nodes that lie outside the
    # coarse triangulation (extrapolated; the supports are left out: on a holes mesh the
    # vertex's support sits on the hole's rim, on either side of the crease; see below)
    from scipy.spatial import Delaunay

    kw = {"holes": holes, "half": True}
    coarse = accordion_mesh(P, sizes=(P.hole_radius, P.w / 2), **kw)
    fine = accordion_mesh(P, sizes=(P.hole_radius / 3, P.w / 4), **kw)
    out = transfer_state(_folded(coarse.vertices), coarse, fine, P)
    use = fine.in_faces
    assert np.max(np.abs(out[use] - _folded(fine.vertices)[use])) < 1e-9
    assert np.array_equal(out[~use], fine.vertices[~use])  # idle grid nodes inside the holes stay at rest
    outside = 0
    for xa, xb in ((-P.l, 0.0), (0.0, P.l)):
        for j in range((P.N + 1) // 2):
            ya, yb = j * P.w, (j + 1) * P.w
            src = coarse.vertices[coarse.in_faces & _in_box(coarse.vertices, xa, xb, ya, yb), :2]
            tgt = fine.vertices[_in_box(fine.vertices, xa, xb, ya, yb) & use, :2]
            outside += int(np.sum(Delaunay(src).find_simplex(tgt) < 0))
    assert (outside > 0) == holes


def test_a_half_state_completes_by_its_mirror_image():
    half = accordion_mesh(P, h_mm=5.0, half=True)
    full = accordion_mesh(P, h_mm=2.5, half=False)
    ym = half.mirror_y
    out = transfer_state(_folded(half.vertices), half, full, P)
    expect = _folded(full.vertices)
    assert np.max(np.abs(out - expect)) < 1e-9
    assert full.vertices[:, 1].max() == pytest.approx(2 * ym)


def test_the_state_is_moved_rigidly_onto_the_supports():
    # a state displaced by a rigid motion: the fixed DOFs end at their rest values, and the
    # state is the rigid motion undone (lengths kept), not the fixed DOFs dragged alone
    from scipy.spatial.transform import Rotation

    mesh = accordion_mesh(P, h_mm=5.0, half=False)
    fixed = rigid_constraints(mesh, P.l)
    x = _folded(mesh.vertices)
    moved = Rotation.from_rotvec([0.05, -0.1, 0.2]).apply(x) + [1.0, -2.0, 3.0]
    out = transfer_state(moved, mesh, mesh, P, fixed)
    assert np.array_equal(out.ravel()[fixed], mesh.vertices.ravel()[fixed])
    assert np.max(np.abs(out - x)) < 1e-8


@pytest.fixture(scope="module")
def sequenced():
    # t = 0.3 mm: holes of 1.27 mm, cheap to resolve (benchmarks/results/sim_convergence_t0.3.csv)
    p = Pattern(N=3, l=12.0, w=10.0, t=0.3)
    r = p.hole_radius
    kw = {"half": True, "holes": True, "mirror_check": False}
    coarse = simulate(p, sizes=(r / 3, p.w / 3), **kw)
    return (p, coarse, simulate(p, sizes=(r / 6, p.w / 3), start=coarse, **kw),
            simulate(p, sizes=(r / 6, p.w / 3), **kw))


def test_a_sequenced_start_reaches_the_protocols_equilibrium(sequenced):
    # measured 2026-12-13: R = 65.6736 mm both, energies 63.485251 N mm both, 13 Newton
    # iterations from the r/3 equilibrium (6 before the start's in-plane relaxation) against
    # 152 for the protocol from flat
    _, coarse, seq, proto = sequenced
    assert seq.success and proto.success
    assert seq.start == {"n_dofs": coarse.model.n_dofs, "h_min_mm": coarse.mesh.h_min, "fallback": False,
                         "newton_iterations": coarse.newton_iterations, "elapsed_s": coarse.elapsed}
    assert measure_R(seq)[0].R == pytest.approx(measure_R(proto)[0].R, rel=1e-5)
    assert seq.energy["total"] == pytest.approx(proto.energy["total"], rel=1e-7)
    assert seq.newton_iterations < proto.newton_iterations / 5
    assert len(seq.stages) == 1 and (seq.stages[0]["s_central"], seq.stages[0]["s_transverse"]) == (1.0, 1.0)


def test_a_start_newton_cannot_finish_falls_back_to_the_protocol(sequenced):
    p, coarse, _, _ = sequenced
    r = p.hole_radius
    res = simulate(p, sizes=(r / 6, p.w / 3), half=True, holes=True, mirror_check=False, start=coarse, max_iter=2)
    assert res.start["fallback"] is True
    assert not res.success  # two iterations per stage cannot fold it from flat either
    assert len(res.stages) >= 2
    # the failed attempt from the start is the first stage record, and the records add up
    assert (res.stages[0]["s_central"], res.stages[0]["s_transverse"], res.stages[0]["success"]) == (1.0, 1.0, False)
    assert res.newton_iterations == sum(s["nit"] for s in res.stages)


def test_a_start_must_be_a_folded_equilibrium_of_the_same_pattern(sequenced):
    p, coarse, _, _ = sequenced
    with pytest.raises(ValueError, match="same pattern"):
        simulate(Pattern(N=3, l=12.0, w=10.0, t=0.2), sizes=(0.2, 3.0), half=True, start=coarse)


def test_a_holes_mesh_started_from_the_mesh_without_holes_reaches_the_protocols_equilibrium(sequenced):
    """The first level of --holes --resolution auto starts from medium without holes (the
    holes' rim nodes extrapolated from the faces).  Measured 2026-12-13: R = 63.631751 mm both
    at r/3, energies 71.398692 N mm both, 9 Newton iterations (15 before the start's in-plane
    relaxation) against 142 from flat."""
    p, coarse, _, _ = sequenced
    plain = simulate(p, "medium", half=True, mirror_check=False)
    r = p.hole_radius
    res = simulate(p, sizes=(r / 3, p.w / 3), half=True, holes=True, mirror_check=False, start=plain)
    assert plain.success and res.success and res.start["fallback"] is False
    assert res.start["n_dofs"] == plain.model.n_dofs
    # the start's own work is reported with it, apart from this mesh's
    assert res.start["newton_iterations"] == plain.newton_iterations > 0
    assert res.start["elapsed_s"] == plain.elapsed
    assert measure_R(res)[0].R == pytest.approx(measure_R(coarse)[0].R, rel=1e-5)
    assert res.energy["total"] == pytest.approx(coarse.energy["total"], rel=1e-7)
    assert res.newton_iterations < coarse.newton_iterations / 5


def _edge_lengths(mesh, x):
    e = np.vstack([mesh.faces[:, [0, 1]], mesh.faces[:, [1, 2]], mesh.faces[:, [2, 0]]])
    return np.linalg.norm(x[e[:, 1]] - x[e[:, 0]], axis=1)


def test_relax_membrane_keeps_an_isometric_state():
    # a fold along the central crease (a mesh line) is an isometry: every triangle's
    # deformation gradient is orthonormal, so the ARAP energy is 0 and the state a fixed point
    from sim.transfer import relax_membrane

    mesh = accordion_mesh(P, sizes=(P.hole_radius / 3, P.w / 4), half=True, holes=True)
    fixed = rigid_constraints(mesh, P.l)
    x = _folded(mesh.vertices)
    out, energy = relax_membrane(x, mesh, fixed, 5)
    assert energy.max() < 1e-20
    assert np.max(np.abs(out - x)) < 1e-9


def test_relax_membrane_restores_the_rest_lengths_of_a_shrunk_sheet():
    # the sheet shrunk by 10% and turned: its ARAP minimum is the rest shape turned (energy 0),
    # which one global solve reaches (every triangle's nearest rotation is then the same)
    from scipy.spatial.transform import Rotation

    from sim.transfer import relax_membrane

    mesh = accordion_mesh(P, h_mm=2.5, half=False)
    x = Rotation.from_rotvec([0.3, -0.2, 0.5]).apply(0.9 * mesh.vertices)
    out, energy = relax_membrane(x, mesh, None, 2)
    assert energy[0] == pytest.approx(0.01 * 2 * 2 * P.l * (P.N + 1) * P.w, rel=1e-9)  # (1 - 0.9)^2 per column
    assert energy[-1] < 1e-20
    assert np.allclose(_edge_lengths(mesh, out), _edge_lengths(mesh, mesh.vertices), rtol=1e-9)


def test_relax_membrane_lowers_the_strain_monotonically_and_keeps_the_supports():
    # a fold with every node displaced at random by 0.05 mm (rms, about 2% of the 2.5 mm
    # edges): the iteration's energy never rises (each half-step minimises it over one set of
    # unknowns), the fixed DOFs stay, and the strain left is a small fraction of the start's
    # (measured: 4.0 -> 0.024 mm^2 in 30 iterations)
    from sim.transfer import relax_membrane

    mesh = accordion_mesh(P, h_mm=2.5, half=True)
    fixed = rigid_constraints(mesh, P.l)
    x = _folded(mesh.vertices) + np.random.default_rng(0).normal(0.0, 0.05, mesh.vertices.shape)
    out, energy = relax_membrane(x, mesh, fixed, 30)
    assert np.all(np.diff(energy) <= 1e-12 * energy[0])
    assert energy[-1] < 0.02 * energy[0]
    assert np.array_equal(out.ravel()[fixed], x.ravel()[fixed])



def test_the_carried_start_is_relaxed_in_plane(sequenced):
    # medium without holes carried onto the r/3 holes mesh: the interpolation compresses the
    # triangles that straddle the source's kinked lines; the relaxation takes most of that
    # membrane energy out (measured 2026-12-13: 12.9 -> 3.4 N mm on the half model, the
    # equilibrium's 3.8) and leaves bending and creases nearly as they were
    from sim.assembly import evaluate
    from sim.simulate import make_model

    p = sequenced[0]
    plain = simulate(p, "medium", half=True, mirror_check=False)
    model = make_model(p, "medium", None, True, None, True, 0.0, (p.hole_radius / 3, p.w / 3))
    raw = evaluate(model, transfer_state(plain.x, plain.mesh, model.mesh, p, model.fixed, relax=0), order=0)
    relaxed = evaluate(model, transfer_state(plain.x, plain.mesh, model.mesh, p, model.fixed), order=0)
    assert relaxed.by_kind["membrane"] < 0.4 * raw.by_kind["membrane"]
    assert relaxed.energy < raw.energy
    assert relaxed.by_kind["bending"] == pytest.approx(raw.by_kind["bending"], rel=0.1)
