"""Observables on analytic shapes: mean-curvature sign and size, Psi_edge of a flat sheet."""

import numpy as np
import pytest

from sim.mesh import build_mesh
from sim.observables import mean_curvature


@pytest.mark.parametrize("alpha", [0, 30])
def test_mean_curvature_of_a_cylinder(alpha):
    mesh = build_mesh(np.linspace(-10, 10, 41), np.linspace(-10, 10, 41), cells="diagonal")
    X = mesh.vertices
    a = np.radians(alpha)
    u = X[:, 0] * np.cos(a) + X[:, 1] * np.sin(a)
    v = -X[:, 0] * np.sin(a) + X[:, 1] * np.cos(a)
    R = 50.0
    # bent towards +z: the +z normal of the sheet points to the axis, like the inside of a
    # sphere, so H = -1/(2R) (a sphere with outward normals has H = +1/R)
    ex, ey = np.array([np.cos(a), np.sin(a), 0]), np.array([-np.sin(a), np.cos(a), 0])
    x = (R * np.sin(u / R))[:, None] * ex + v[:, None] * ey + (R * (1 - np.cos(u / R)))[:, None] * [0, 0, 1]
    H = mean_curvature(x, X, mesh.faces, mesh.inside)
    inner = np.hypot(X[:, 0], X[:, 1]) < 7
    assert np.median(H[inner]) == pytest.approx(-1 / (2 * R), rel=0.01)
    assert np.all(np.isfinite(H))


def test_flat_sheet_has_zero_mean_curvature():
    mesh = build_mesh(np.linspace(0, 5, 6), np.linspace(0, 4, 5), cells="diagonal")
    H = mean_curvature(mesh.vertices, mesh.vertices, mesh.faces, mesh.inside)
    assert np.abs(H).max() < 1e-12
