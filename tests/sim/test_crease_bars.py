"""Crease bars (the thermal folding's strain along the creases, sim.crease_bars): rigid
motions, the paper's strain and an analytic strip (finite differences: tests/sim/test_assembly.py)."""

import math

import numpy as np
import pytest
import scipy.sparse.linalg as spla
from scipy.spatial.transform import Rotation

from accordion.pattern import Pattern
from sim.assembly import build_model, evaluate
from sim.boundary import rigid_constraints
from sim.crease_bars import bar_energy, thermal_crease_strain
from sim.mesh import CENTRAL, TRANSVERSE, accordion_mesh


def test_thermal_strain_is_the_papers_half_top_expansion():
    # pi - Psi0 = A alpha dT S0 / t with A = 2.8, Psi0 = 90 deg, S0 = 3t: alpha dT = 0.187 (the
    # supplementary's dT = 0.187 K at alpha = 1 /K); the mid-surface takes half of it.
    eps = thermal_crease_strain(math.pi / 2, 0.1, 0.3)
    assert eps == pytest.approx(0.187 / 2, rel=1e-3)
    assert thermal_crease_strain(math.pi / 2, 0.02, 0.06) == pytest.approx(eps)  # S0 = 3t: no t
    assert thermal_crease_strain(math.pi, 0.1, 0.3) == 0.0


def test_bar_energy_rigid_motion_and_rest_length():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(6, 3))
    nodes = np.array([[0, 1], [2, 3], [4, 5]])
    L0 = np.linalg.norm(x[nodes[:, 1]] - x[nodes[:, 0]], axis=1)
    EA = np.array([1.0, 2.0, 3.0])
    e, g, _ = bar_energy(x, nodes, L0, EA, L0, order=1)
    assert np.abs(e).max() < 1e-28 and np.abs(g).max() < 1e-14
    y = x @ Rotation.from_rotvec([0.3, -1.1, 0.5]).as_matrix().T + 4.0
    e, g, _ = bar_energy(y, nodes, L0, EA, L0, order=1)
    assert np.abs(e).max() < 1e-26 and np.abs(g).max() < 1e-12
    # a bar 10% too short: W = EA/(2 L0) (0.1 L0)^2
    e, _, _ = bar_energy(x, nodes, L0, EA, 1.1 * L0, order=0)
    np.testing.assert_allclose(e, 0.5 * EA * 0.01 * L0, rtol=1e-12)


def test_strip_with_a_strained_crease_stretches_by_the_stiffness_ratio():
    """A long flat strip 2l wide with its central crease wanting the strain eps: far from the
    ends (Saint-Venant) the cross-sections stay plane and the axial force vanishes,
    EA (e - eps) + E t 2l e = 0, so e = EA eps / (EA + E t 2 l) = S0 eps / (S0 + l) with
    EA = E t 2 S0 (plane stress, free long edges).  Held flat (z fixed), the transverse
    creases not strained (s = 0)."""
    p = Pattern(N=1, l=1.0, w=30.0)
    eps = 0.05
    mesh = accordion_mesh(p, h_mm=0.5)
    X = mesh.vertices
    fixed = np.union1d(rigid_constraints(mesh, p.l), 3 * np.arange(len(X)) + 2)
    model = build_model(mesh, E=p.E, nu=p.nu, t=p.t, S0=p.S0, fixed=fixed, crease_strain=eps)
    x = X.copy()
    for _ in range(8):
        ev = evaluate(model, x, 1.0, 0.0)
        x = x - spla.spsolve(ev.hess.tocsc(), ev.grad).reshape(-1, 3)
    assert np.abs(evaluate(model, x, 1.0, 0.0, 1).grad).max() < 1e-9
    assert np.abs(x[:, 2]).max() == 0.0
    expected = p.S0 * eps / (p.S0 + p.l)
    ys = mesh.ys
    a, b = ys[np.argmin(np.abs(ys - 8.0))], ys[np.argmin(np.abs(ys - 22.0))]
    for xc in (-p.l, 0.0, p.l):  # both free edges and the crease stretch alike
        ia = np.argmin(np.hypot(X[:, 0] - xc, X[:, 1] - a))
        ib = np.argmin(np.hypot(X[:, 0] - xc, X[:, 1] - b))
        strain = (x[ib, 1] - x[ia, 1]) / (b - a) - 1.0
        assert strain == pytest.approx(expected, rel=0.03)
    # the central crease is a mountain (+eps); the transverse crease is M on one side, V on the other
    assert np.all(model.bars[3][model.bars[4] == CENTRAL] == eps)
    assert set(model.bars[3][model.bars[4] == TRANSVERSE]) == {eps, -eps}


def test_no_bars_by_default():
    p = Pattern(N=3, l=8.0, w=5.0)
    model = build_model(accordion_mesh(p, "medium"), E=p.E, nu=p.nu, t=p.t)
    assert model.bars is None and model.crease_strain == 0.0
    assert "crease_stretch" not in evaluate(model, model.mesh.vertices, 1.0, 1.0, 0).by_kind
