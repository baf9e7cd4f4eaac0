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
