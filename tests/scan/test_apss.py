"""APSS curvature on analytic surfaces (exact H, K, k1, k2 known)."""

import numpy as np
import pytest

from accordion.synthetic import rotation_matrix
from scan.apss import apss_curvature, point_radii
from scan.surfaces import cylinder, saddle, sphere, torus
from scan.trust import trusted_mask


@pytest.fixture(scope="module")
def sph():
    return sphere(R=50.0, n=20000)


def test_sphere_is_exact_and_H_is_half_the_trace(sph):
    c = apss_curvature(sph.vertices, sph.normals, filter_scale=10)
    # the algebraic sphere fits a sampled sphere exactly: round-off only
    np.testing.assert_allclose(c.mean, 1 / 50.0, rtol=1e-9)
    np.testing.assert_allclose(c.gaussian, 1 / 50.0**2, rtol=1e-9)
    np.testing.assert_allclose(c.k1, 1 / 50.0, rtol=1e-6)
    np.testing.assert_allclose(c.k2, 1 / 50.0, rtol=1e-6)
    # MeshLab's "Mean" is the trace k1 + k2 = 2H (shared/research/scan-apss.md)
    np.testing.assert_allclose(c.mean_meshlab, 2 / 50.0, rtol=1e-9)
    assert c.filter_scale == 10


def test_sign_follows_the_normals(sph):
    c = apss_curvature(sph.vertices, -sph.normals, filter_scale=5)
    np.testing.assert_allclose(c.mean, -1 / 50.0, rtol=1e-9)
    np.testing.assert_allclose(c.gaussian, 1 / 50.0**2, rtol=1e-9)


def test_filter_scale_multiplies_the_d16_radius(sph):
    c = apss_curvature(sph.vertices, sph.normals, filter_scale=3)
    np.testing.assert_allclose(c.support, 3 * point_radii(sph.vertices))
    c2 = apss_curvature(sph.vertices, sph.normals, support=7.5)
    np.testing.assert_allclose(c2.support, 7.5)
    assert c2.filter_scale is None


def test_rigid_motion_invariance():
    S = torus(n=20000)
    Q = rotation_matrix(np.array([1.0, 2.0, 3.0]), 0.7)
    a = apss_curvature(S.vertices, S.normals)
    b = apss_curvature(S.vertices @ Q.T + np.array([300.0, -200.0, 50.0]), S.normals @ Q.T)
    np.testing.assert_allclose(b.mean, a.mean, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(b.gaussian, a.gaussian, rtol=1e-5, atol=1e-10)


def test_where_computes_the_same_values_on_a_subset():
    S = saddle(n=20000)
    full = apss_curvature(S.vertices, S.normals)
    mask = np.zeros(len(S.vertices), bool)
    mask[::7] = True
    part = apss_curvature(S.vertices, S.normals, where=mask)
    np.testing.assert_allclose(part.mean[mask], full.mean[mask], rtol=1e-12)
    assert np.all(np.isnan(part.mean[~mask]))


@pytest.mark.parametrize(
    "make, tol_H, tol_K",
    [
        # measured (docs/scan_accuracy.md): cylinder 1e-6, torus 2e-3, saddle 3e-4 median
        # relative error of H at 20k vertices, s = 10; tolerances 5-10x above
        (lambda: cylinder(n=20000), 1e-5, 1e-5),
        (lambda: torus(n=20000), 1e-2, 1e-2),
        (lambda: saddle(n=20000), 3e-3, 3e-3),
    ],
)
def test_analytic_surfaces_away_from_boundaries(make, tol_H, tol_K):
    S = make()
    c = apss_curvature(S.vertices, S.normals, filter_scale=10)
    t = trusted_mask(S.vertices, S.faces, c)
    assert t.sum() > 0.3 * len(t)
    kmax = np.abs(S.k1).max()
    eH = np.abs(c.mean - S.H)[t] / kmax
    eK = np.abs(c.gaussian - S.K)[t] / kmax**2
    e1 = np.abs(c.k1 - S.k1)[t] / kmax
    e2 = np.abs(c.k2 - S.k2)[t] / kmax
    assert np.median(eH) < tol_H
    assert np.median(eK) < tol_K
    assert np.median(e1) < 2 * tol_H and np.median(e2) < 2 * tol_H


def test_boundary_vertices_are_biased_and_flagged():
    S = cylinder(n=20000)
    c = apss_curvature(S.vertices, S.normals, filter_scale=10)
    t = trusted_mask(S.vertices, S.faces, c)
    rel = np.abs(c.mean - S.H) / S.H
    assert np.percentile(rel[t], 99) < 0.01
    assert np.percentile(rel[~t], 90) > 0.05  # APSS errs by tens of percent near open edges


def test_noise_robustness_of_s10():
    # 0.2% of R normal noise; research notes: median 1.4-5% at 10k-40k vertices
    S = sphere(R=50.0, n=20000, noise=0.1, rng=np.random.default_rng(1))
    c = apss_curvature(S.vertices, S.normals, filter_scale=10)
    rel = np.abs(c.mean * 50.0 - 1)
    assert np.median(rel) < 0.06


def test_bad_input():
    with pytest.raises(ValueError, match="shape"):
        apss_curvature(np.zeros((30, 2)), np.zeros((30, 2)))
    P = np.random.default_rng(0).normal(size=(40, 3))
    with pytest.raises(ValueError, match="filter_scale"):
        apss_curvature(P, P, filter_scale=-1)
    P[3, 0] = np.nan
    with pytest.raises(ValueError, match="finite"):
        apss_curvature(P, np.ones_like(P))


def test_eval_spacing_interpolates_at_small_cost():
    S = torus(n=40000, noise=0.1, rng=np.random.default_rng(2))
    full = apss_curvature(S.vertices, S.normals, filter_scale=10)
    fast = apss_curvature(S.vertices, S.normals, filter_scale=10, eval_spacing=0.25)
    assert 0.1 < fast.evaluated.mean() < 0.3
    np.testing.assert_array_equal(fast.mean[fast.evaluated], full.mean[fast.evaluated])
    k = np.abs(S.k1).max()
    e_full = np.median(np.abs(full.mean - S.H)) / k
    e_fast = np.median(np.abs(fast.mean - S.H)) / k
    # measured (benchmarks/results/scan_apss.md): interpolation does not add error under noise
    assert e_fast < 1.1 * e_full


@pytest.mark.parametrize("cloud", ["uniform", "planar", "duplicates", "two clusters", "tiny"])
def test_point_radii_equal_a_kd_tree(cloud):
    """The grid search is exact: the same 16th-neighbour distances as scipy's KD-tree, also
    on a flat cloud (a degenerate grid axis), repeated points, far-apart clusters (empty
    cells between) and fewer points than the rank."""
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(3)
    P = {"uniform": lambda: rng.random((4000, 3)),
         "planar": lambda: np.c_[rng.random((4000, 2)) * 50, np.zeros(4000)],
         "duplicates": lambda: np.repeat(rng.random((200, 3)), 12, axis=0),
         "two clusters": lambda: np.r_[rng.random((300, 3)), 500 + rng.random((300, 3))],
         "tiny": lambda: rng.random((9, 3))}[cloud]()
    ref = 0.5 * cKDTree(P).query(P, k=min(16, len(P)))[0][:, -1]
    np.testing.assert_array_equal(point_radii(P), ref)


def test_knn_finds_the_kd_tree_neighbours_also_for_queries_off_the_grid():
    from scipy.spatial import cKDTree

    from scan import _apss_kernel
    from scan.apss import _cells, _knn_cell

    rng = np.random.default_rng(4)
    S = rng.random((3000, 3)) * [40, 40, 2]
    Q = rng.random((500, 3)) * [60, 60, 10] - [10, 10, 4]  # some outside the points' box
    order, starts, dims, lo, cell = _cells(S, _knn_cell(S, 6))
    d, j = _apss_kernel.knn(Q, S[order], starts, dims, lo, cell, 6, False)
    dr, jr = cKDTree(S).query(Q, k=6)
    np.testing.assert_allclose(d, dr, rtol=1e-12)
    np.testing.assert_array_equal(order[j], jr)


def _mls_f(cb, m, y):
    from scan._apss_kernel import _fit_sphere

    ok, uc, l0, l1, l2, uq, _ = _fit_sphere(y[0], y[1], y[2], cb, m, 1.0)
    assert ok
    return uc + l0 * y[0] + l1 * y[1] + l2 * y[2] + uq * (y @ y)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_curvature_is_the_weingarten_map_of_the_mls_function_by_finite_differences(seed):
    """The kernel's exact derivatives (gradient pass, then the tangent block of the Hessian in
    forward mode) against central differences of f(y) = s_u(y)(y), the sphere fitted at y
    evaluated at y: H, K, k1, k2 agree to 1e-6 relative (FD truncation ~1e-8 at this step)."""
    from scan import _apss_kernel as K

    rng = np.random.default_rng(seed)
    m = 400
    xy = rng.uniform(-1.0, 1.0, (m, 2)) * 6.0
    a, b, c = rng.uniform(-0.05, 0.05, 3)
    z = a * xy[:, 0] ** 2 + b * xy[:, 0] * xy[:, 1] + c * xy[:, 1] ** 2 + rng.normal(0, 0.02, m)
    p = np.column_stack([xy, z])
    n = np.column_stack([-(2 * a * xy[:, 0] + b * xy[:, 1]), -(b * xy[:, 0] + 2 * c * xy[:, 1]), np.ones(m)])
    n += rng.normal(0, 0.02, n.shape)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    h = rng.uniform(6.0, 9.0, m)  # the neighbours' own supports differ
    cb = np.zeros((K.N_ROWS, m))
    cb[K._PX], cb[K._PY], cb[K._PZ] = p.T
    cb[K._NX], cb[K._NY], cb[K._NZ] = n.T
    cb[K._PN] = np.einsum("ij,ij->i", p, n)
    cb[K._PP] = np.einsum("ij,ij->i", p, p)
    cb[K._IH2] = 1.0 / h**2
    y = np.array([0.3, -0.2, 0.05])
    out = K._curvature_at(y[0], y[1], y[2], cb, m, 1.0, np.empty((K.N_KERNEL, m)), np.empty((9, K.N_KERNEL)))
    assert out[0]
    e = 1e-3
    E = np.eye(3) * e
    g = np.array([(_mls_f(cb, m, y + E[i]) - _mls_f(cb, m, y - E[i])) / (2 * e) for i in range(3)])
    f0 = _mls_f(cb, m, y)
    Hf = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            Hf[i, j] = (_mls_f(cb, m, y + E[i] + E[j]) - _mls_f(cb, m, y + E[i] - E[j])
                        - _mls_f(cb, m, y - E[i] + E[j]) + _mls_f(cb, m, y - E[i] - E[j])) / (4 * e * e)
    assert abs(f0) < 1.0  # near the surface
    nrm = g / np.linalg.norm(g)
    T = np.linalg.svd(np.eye(3) - np.outer(nrm, nrm))[0][:, :2]  # tangent basis
    W = T.T @ Hf @ T / np.linalg.norm(g)
    k2, k1 = np.linalg.eigvalsh(W)
    scale = max(abs(k1), abs(k2))
    np.testing.assert_allclose(out[5:8], nrm, atol=1e-7)
    np.testing.assert_allclose([out[1], out[3], out[4]], [(k1 + k2) / 2, k1, k2], rtol=0, atol=1e-6 * scale)
    np.testing.assert_allclose(out[2], k1 * k2, rtol=0, atol=1e-6 * scale**2)
    assert scale > 1e-3  # a curved patch: the check is not trivially 0 = 0


@pytest.mark.parametrize("split", [1, 2, 3])
def test_gather_buffer_holds_every_block_of_cells(split):
    """The gather buffer (``capacity``) must hold every (2 split + 1)^3 block of cells, and the
    cells must be small enough that every point within 1 + margin supports lies inside such
    a block (the kernel does not bounds-check)."""
    from scan import _apss_kernel as K
    from scan.apss import _grid

    rng = np.random.default_rng(split)
    P = rng.normal(size=(3000, 3)) * [10.0, 10.0, 1.0]
    h = rng.uniform(1.0, 2.0, 3000)
    g = _grid(P, h, split)
    assert g.reach == split
    assert g.cell * split >= (1 + K.GATHER_MARGIN) * h.max() * (1 - 1e-12)
    counts = np.diff(g.starts).reshape(tuple(g.dims))
    k = split
    brute = max(counts[max(i - k, 0):i + k + 1, max(j - k, 0):j + k + 1, max(m - k, 0):m + k + 1].sum()
                for i in range(g.dims[0]) for j in range(g.dims[1]) for m in range(g.dims[2]))
    assert g.capacity == brute


def test_a_support_larger_than_the_surface_trusts_nothing():
    """A closed-around open cylinder (arc 360 deg, R = 15 mm, 40 mm long) at filter scale
    300: both rims are smaller than a quarter of the support, and until 2026-12-13 both
    were ignored as 'small holes', so every vertex was trusted and H read 30% high
    (outside check).  A surface's own edges (loops at least half the largest) always
    count, and a support beyond half the surface's diagonal is never trusted."""
    from scan.surfaces import cylinder
    from scan.trust import boundary_distance, trusted_mask

    S = cylinder(R=15.0, length=40.0, arc_deg=360.0, n=8000)
    import trimesh

    tm = trimesh.Trimesh(S.vertices, S.faces, process=True)  # the seam merged: two rims
    V, F = np.asarray(tm.vertices), np.asarray(tm.faces)
    N = tm.vertex_normals
    d = boundary_distance(V, F, min_hole=1000.0)  # both rims far below min_hole, but the largest
    assert np.isfinite(d).all() and d.max() < 20.1
    c = apss_curvature(V, N, filter_scale=300.0)
    assert not trusted_mask(V, F, c).any()
    c10 = apss_curvature(V, N, filter_scale=10.0)
    t10 = trusted_mask(V, F, c10)
    assert t10.mean() > 0.5
    assert np.median(np.abs(c10.mean[t10] - 1 / 30)) < 1e-3


def test_eval_spacing_evaluates_where_the_map_is_steep(monkeypatch):
    """With eval_spacing, vertices whose evaluated neighbours disagree (a crease's ridge of H)
    are evaluated, not interpolated.  Outside check (2026-12-13): on an accordion scan the
    interpolated map was 3e-3 1/mm off the every-vertex one in the median and 1.7e-2 at the
    95th percentile (p95 |H| 0.14), and K != k1 k2 (H^2 < K at 242 vertices).  Measured now on
    this scan: the 95th percentile of |dH| 3.4% of p95 |H| (11.9% before), K = k1 k2 and
    H = (k1 + k2) / 2 everywhere; on a smooth sphere no extra vertex is evaluated."""
    import scan.apss
    from scan.io import vertex_normals
    from scan.synthetic import accordion_scan

    A = accordion_scan(rng=np.random.default_rng(3))
    V, Nn = A.vertices, vertex_normals(A.vertices, A.faces)
    ref = apss_curvature(V, Nn, filter_scale=10)
    fast = apss_curvature(V, Nn, filter_scale=10, eval_spacing=0.25)
    ok = np.isfinite(ref.mean) & np.isfinite(fast.mean)
    scale = np.percentile(np.abs(ref.mean[ok]), 95)
    assert np.percentile(np.abs(fast.mean - ref.mean)[ok], 95) < 0.06 * scale
    f = np.isfinite(fast.mean)
    assert np.allclose(fast.gaussian[f], fast.k1[f] * fast.k2[f], rtol=1e-9, atol=1e-15)
    assert np.allclose(fast.mean[f], 0.5 * (fast.k1[f] + fast.k2[f]), rtol=1e-9, atol=1e-15)
    assert 0.2 < fast.evaluated.mean() < 1.0  # more than the voxel representatives, not all
    S = sphere(R=40.0, n=20000)
    a = apss_curvature(S.vertices, S.normals, filter_scale=10, eval_spacing=0.25)
    monkeypatch.setattr(scan.apss, "REFINE_SPREAD", np.inf)
    b = apss_curvature(S.vertices, S.normals, filter_scale=10, eval_spacing=0.25)
    assert a.evaluated.sum() == b.evaluated.sum()
