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


def test_twist_and_regime_do_not_depend_on_which_mirror_image_is_reached():
    """A state that breaks the pattern's mirror symmetry (about the middle crease) can be
    reached as either of two mirror images (measured: N=7 l=15 w=10 ended as one or the
    other in fresh processes, twist contrast 1.40 or 2.21 on the one face measured then).
    The mirror face is measured too and the regime pools both: the image of a state gives
    the profiles swapped and the same contrast."""
    from accordion.pattern import Pattern
    from sim.observables import twist_profile
    from sim.regime import classify_regime
    from sim.simulate import make_model

    p = Pattern(N=3, l=20.0, w=10.0)
    model = make_model(p, "medium", h_mm=p.w / 1.5, half=False)
    X = model.mesh.vertices
    L = (p.N + 1) * p.w
    # an asymmetric (made-up, smooth) deformed state: twist growing along y
    rng = np.random.default_rng(0)
    a = 0.02 * (1 + X[:, 1] / L)
    z = a * X[:, 0] * X[:, 1] + 0.01 * rng.normal(size=len(X))
    x = np.column_stack([X[:, 0], X[:, 1] + 0.1 * np.sin(X[:, 0]), z])
    # the image: node at (X, L - Y) takes the reflection y -> L - y of the node at (X, Y)
    key = {(round(u, 9), round(v, 9)): i for i, (u, v) in enumerate(X[:, :2])}
    perm = np.array([key[(round(u, 9), round(L - v, 9))] for u, v in X[:, :2]])
    xm = x[perm] * [1.0, -1.0, 1.0] + [0.0, L, 0.0]

    class R:  # the attributes twist_profile reads
        mesh, pattern = model.mesh, p

    r1, r2 = R(), R()
    r1.x, r2.x = x, xm
    t1, t2 = twist_profile(r1), twist_profile(r2)
    for side in ("left", "right"):
        np.testing.assert_allclose(t1[f"phi_{side}_rad"], t2[f"phi_{side}_mirror_rad"], atol=1e-12)
        np.testing.assert_allclose(t1[f"phi_{side}_mirror_rad"], t2[f"phi_{side}_rad"], atol=1e-12)
    assert not np.allclose(t1["phi_left_rad"], t1["phi_left_mirror_rad"])  # the state is asymmetric
    c1 = classify_regime(x, X, p, t1)["twist_contrast"]
    c2 = classify_regime(xm, X, p, t2)["twist_contrast"]
    assert c1 == pytest.approx(c2, rel=1e-12)


def test_a_symmetric_state_turns_symmetrically_at_its_vertices():
    """The half model's state is mirror-symmetric, so are its turning angles when the
    vertices are taken where the transverse creases cross (rest y = k w).  N=5 l=45 w=10
    t=0.3 with holes, whose faces bend next to the crease: searched, the six lines broke at
    21.7, 15.0, 3.9, -5.2, -19.3 mm from the middle and turned 7.9, 5.1, 5.5, 5.9, 11.2 deg
    (measured 2026-12-14); known, 10.3, 4.0, 6.2, 4.0, 10.3 (~12-40 s)."""
    from accordion.pattern import Pattern
    from sim.observables import measure_R
    from sim.simulate import simulate

    p = Pattern(N=5, l=45.0, w=10.0, t=0.3)
    res = simulate(p, holes=True, sizes=(p.hole_radius / 4.5, p.w / 3), half=True, mirror_check=False)
    assert res.success
    m, _ = measure_R(res)
    th = np.degrees(m.turning_angles)
    assert len(th) == 5 and np.all(th > 0) and not m.zigzag
    np.testing.assert_allclose(th, th[::-1], rtol=0, atol=1e-6)
    v = m.segmentation.vertices  # kinks about w apart along the chord, symmetric about the middle
    np.testing.assert_allclose(np.linalg.norm(np.diff(v, axis=0), axis=1), p.w, rtol=0.1)
    # without holes a node sits at each vertex and belongs to both of its pieces
    q = Pattern(N=5, l=30.0, w=10.0, t=0.3)
    th = np.degrees(measure_R(simulate(q, h_mm=q.w / 1.5, half=True, mirror_check=False))[0].turning_angles)
    assert len(th) == 5 and np.all(th > 0)
    np.testing.assert_allclose(th, th[::-1], rtol=0, atol=1e-6)
