"""Face bending (Bergou model on coarse meshes, Kirchhoff plate stencil on grids): a sheet
bent into a cylinder of curvature c must
store (B/2) c^2 per unit area, whatever the angle between the cylinder and the mesh."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sim.bending import bending_matrix, cotan_laplacian
from sim.mesh import build_mesh, graded_nodes

B = 0.4


def _cylinder_energy_ratio(xs, ys, alpha_deg, c=0.05, cells="diagonal"):
    mesh = build_mesh(xs, ys, cells=cells)
    X = mesh.vertices
    a = np.radians(alpha_deg)
    u = X[:, 0] * np.cos(a) + X[:, 1] * np.sin(a)
    v = -X[:, 0] * np.sin(a) + X[:, 1] * np.cos(a)
    R = 1 / c
    x = np.column_stack([R * np.sin(u / R), v, R * (1 - np.cos(u / R))])
    inside = np.hypot(X[:, 0], X[:, 1]) < 12  # away from the free boundary
    K = bending_matrix(X, mesh.faces, inside, B)
    _, area = cotan_laplacian(X, mesh.faces)
    return 0.5 * x.ravel() @ (K @ x.ravel()) / (0.5 * B * c**2 * area[inside].sum())


@pytest.mark.parametrize("cells_x, cells_y", [(30, 30), (30, 15)])
@pytest.mark.parametrize("alpha", [0, 30, 45, 60, 90])
def test_cylinder_energy_independent_of_orientation(alpha, cells_x, cells_y):
    xs = np.linspace(-20, 20, cells_x + 1)
    ys = np.linspace(-20, 20, cells_y + 1)
    # issue 3 asks for 5%; measured: within 0.3% (square and 2:1 cells)
    assert _cylinder_energy_ratio(xs, ys, alpha) == pytest.approx(1.0, rel=0.01)


@pytest.mark.parametrize("alpha", [0, 30, 45])
def test_cylinder_energy_on_graded_mesh(alpha):
    half = graded_nodes(0.0, 20.0, 0.5, 3.0)
    xs = np.concatenate([-half[::-1], half[1:]])
    assert _cylinder_energy_ratio(xs, xs, alpha) == pytest.approx(1.0, rel=0.01)


def test_rigid_motions_store_no_bending_energy():
    mesh = build_mesh(np.linspace(0, 10, 6), np.linspace(0, 8, 5), cells="diagonal")
    K = bending_matrix(mesh.vertices, mesh.faces, mesh.inside, B)
    R = Rotation.from_rotvec([0.7, -0.2, 1.3]).as_matrix()
    x = mesh.vertices @ R.T + [3.0, 1.0, -2.0]
    assert abs(0.5 * x.ravel() @ (K @ x.ravel())) < 1e-10


def _plate_ratio(xs, ys, alpha_deg, c=0.05, nu=0.4):
    from sim.plate import plate_energy, plate_stencils

    mesh = build_mesh(xs, ys, cells="diagonal")
    X = mesh.vertices
    a = np.radians(alpha_deg)
    u = X[:, 0] * np.cos(a) + X[:, 1] * np.sin(a)
    v = -X[:, 0] * np.sin(a) + X[:, 1] * np.cos(a)
    x = np.column_stack([np.sin(c * u) / c, v, (1 - np.cos(c * u)) / c])
    nodes, coef, area = plate_stencils(mesh)
    e, _, _ = plate_energy(x, nodes, coef, area, B, nu, 0)
    inside = np.hypot(*X[nodes[:, 0], :2].T) < 12
    return e[inside].sum() / (0.5 * B * c**2 * area[inside].sum())


@pytest.mark.parametrize("alpha", [0, 30, 45, 90])
@pytest.mark.parametrize("cells_y", [30, 15])
def test_plate_element_cylinder_any_orientation(alpha, cells_y):
    xs = np.linspace(-20, 20, 31)
    ys = np.linspace(-20, 20, cells_y + 1)
    # measured within 0.3%; the bound is 5%
    assert _plate_ratio(xs, ys, alpha) == pytest.approx(1.0, rel=0.01)


def test_plate_element_twist_energy():
    """A twist z = tau x y stores B (1 - nu) tau^2 per area (small deflection)."""
    from sim.plate import plate_energy, plate_stencils

    mesh = build_mesh(np.linspace(-5, 5, 21), np.linspace(-5, 5, 21), cells="diagonal")
    X = mesh.vertices
    tau, nu = 1e-4, 0.4
    x = X + np.column_stack([0 * X[:, 0], 0 * X[:, 0], tau * X[:, 0] * X[:, 1]])
    nodes, coef, area = plate_stencils(mesh)
    e, _, _ = plate_energy(x, nodes, coef, area, B, nu, 0)
    assert e.sum() / area.sum() == pytest.approx(B * (1 - nu) * tau**2, rel=1e-4)


def test_plate_element_finite_differences():
    from sim.plate import plate_energy, plate_stencils

    mesh = build_mesh(np.linspace(0, 3, 5), np.linspace(0, 2, 4), cells="diagonal")
    nodes, coef, area = plate_stencils(mesh)
    rng = np.random.default_rng(0)
    x = mesh.vertices + 0.1 * rng.normal(size=mesh.vertices.shape)
    _, g, H = plate_energy(x, nodes, coef, area, B, 0.4, 2)
    eps = 1e-6
    for el in range(len(nodes)):
        for q in range(27):
            j, i = divmod(q, 3)
            xp, xm = x.copy(), x.copy()
            xp[nodes[el, j], i] += eps
            xm[nodes[el, j], i] -= eps
            sl = slice(el, el + 1)
            ep = plate_energy(xp, nodes[sl], coef[sl], area[sl], B, 0.4, 1)
            em = plate_energy(xm, nodes[sl], coef[sl], area[sl], B, 0.4, 1)
            assert (ep[0][0] - em[0][0]) / (2 * eps) == pytest.approx(g[el, q], abs=1e-7 * np.abs(g).max())
            fd = (ep[1][0] - em[1][0]) / (2 * eps)
            np.testing.assert_allclose(fd, H[el, q], atol=1e-7 * np.abs(H).max())
