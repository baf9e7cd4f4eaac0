"""Total energy on accordion meshes: FD gradient and Hessian (full and half models),
zero energy of the flat sheet, rigid-motion invariance."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from accordion.pattern import Pattern
from sim.assembly import build_model, evaluate
from sim.mesh import accordion_mesh

from ._strips import check_derivatives


@pytest.mark.parametrize("resolution", ["coarse", "medium"])
@pytest.mark.parametrize("half", [False, True])
@pytest.mark.parametrize("crease_strain", [0.0, 0.09])  # with the thermal creases' bars (sim.crease_bars)
def test_fd_gradient_and_hessian(resolution, half, crease_strain):
    p = Pattern(N=3, l=8.0, w=5.0)
    mesh = accordion_mesh(p, resolution, half=half)
    model = build_model(mesh, E=p.E, nu=p.nu, t=p.t, fixed=[0, 1, 2], crease_strain=crease_strain)
    rng = np.random.default_rng(3)
    x = mesh.vertices + rng.normal(scale=0.2, size=mesh.vertices.shape)
    ev = evaluate(model, x, 0.6, 0.3)
    assert (ev.by_kind.get("crease_stretch", 0.0) > 0) == (crease_strain > 0)
    v = rng.normal(size=x.shape)
    v.ravel()[model.fixed] = 0
    eps = 1e-6
    ep, em = evaluate(model, x + eps * v, 0.6, 0.3), evaluate(model, x - eps * v, 0.6, 0.3)
    assert (ep.energy - em.energy) / (2 * eps) == pytest.approx(ev.grad @ v.ravel(), rel=1e-6)
    Hv = ev.hess @ v.ravel()
    np.testing.assert_allclose((ep.grad - em.grad) / (2 * eps), Hv, atol=1e-6 * np.abs(Hv).max())


def test_flat_sheet_unfolded_has_no_energy_and_rigid_motions_cost_nothing():
    p = Pattern(N=3, l=8.0, w=5.0)
    mesh = accordion_mesh(p, "medium")
    model = build_model(mesh, E=p.E, nu=p.nu, t=p.t)
    R = Rotation.from_rotvec([0.2, 0.9, -0.4]).as_matrix()
    x = mesh.vertices @ R.T + [1.0, -3.0, 2.0]
    ev = evaluate(model, x, 0.0, 0.0, 1)
    assert abs(ev.energy) < 1e-10
    assert np.abs(ev.grad).max() < 1e-8


def test_mesh_follows_every_crease():
    p = Pattern(N=5, l=12.0, w=5.0)
    mesh = accordion_mesh(p, "medium")
    X = mesh.vertices
    for i in range(1, p.N + 1):
        assert np.any(np.isclose(mesh.ys, i * p.w, atol=1e-12))
    creases = mesh.hinge_kind > 0
    length = np.linalg.norm(X[mesh.hinges[creases, 1]] - X[mesh.hinges[creases, 0]], axis=1).sum()
    total = (p.N + 1) * p.w + p.N * 2 * p.l
    assert length == pytest.approx(total, rel=1e-12)


def test_holes_at_vertices():
    """Holes of radius sqrt(2) S0 (paper, supplementary): no triangle centroid inside,
    nodes left in the holes are fixed, and the energy still matches finite differences."""
    from sim.boundary import rigid_constraints

    p = Pattern(N=3, l=4.0, w=3.0)
    mesh = accordion_mesh(p, h_mm=1.5, holes=True)
    r = np.sqrt(2) * p.S0
    cen = mesh.vertices[mesh.faces].mean(axis=1)[:, :2]
    d = np.min(np.linalg.norm(cen[:, None] - p.vertices()[None], axis=2), axis=1)
    assert d.min() >= r
    assert (~mesh.in_faces).sum() >= p.N  # at least the vertex nodes themselves
    fixed = rigid_constraints(mesh, p.l)
    orphans = np.flatnonzero(~mesh.in_faces)
    assert set((3 * orphans).tolist()) <= set(fixed.tolist())
    model = build_model(mesh, E=p.E, nu=p.nu, t=p.t, fixed=fixed)
    rng = np.random.default_rng(5)
    x = mesh.vertices + rng.normal(scale=0.05, size=mesh.vertices.shape)
    check_derivatives(model, x, 0.5, 0.5, rng)
