import math

import numpy as np
import pytest

from accordion.polyline import (
    arc_length,
    detect_vertices,
    kappa_discrete,
    resample,
    segment_polyline,
    turning_angles,
)
from accordion.synthetic import kinked_crease


def test_turning_angles_constructed_polyline():
    # A square traversed counter-clockwise turns +90 deg at each corner.
    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]], float)
    assert np.allclose(np.degrees(turning_angles(sq)), [90, 90, 90])
    zig = np.array([[0, 0], [1, 0], [2, 1], [3, 1]], float)
    assert np.allclose(np.degrees(turning_angles(zig)), [45, -45])


def test_eq1_on_constructed_polyline():
    N, w, phi = 9, 20.0, math.radians(5)
    c = kinked_crease(N, w, phi)
    poly = np.vstack([c.ends[:1], c.vertices, c.ends[1:]])
    th = turning_angles(poly)
    # traversed left to right, an arch turns clockwise: negative in the x-y frame
    assert np.allclose(th, -phi)
    kappa = kappa_discrete(-th, N, w)
    assert kappa == pytest.approx(N * phi / ((N + 1) * w), rel=1e-12)
    # relation to the vertex circle: kappa R_v = N/(N+1) (phi/2)/sin(phi/2)
    assert kappa * c.R_vertex == pytest.approx(N / (N + 1) * (phi / 2) / math.sin(phi / 2), rel=1e-12)


def test_arc_length_and_resample():
    P = np.array([[0, 0], [3, 4], [3, 10]], float)
    assert np.allclose(arc_length(P), [0, 5, 11])
    Q = resample(P, 12)
    assert np.allclose(np.diff(arc_length(Q)), 1.0)


@pytest.mark.parametrize("N", [1, 3, 9, 22])
def test_segmentation_exact_on_noise_free_crease(N):
    c = kinked_crease(N, 14.3, math.radians(6), samples_per_segment=40)
    seg = segment_polyline(c.points, N + 1)
    assert np.allclose(seg.vertices, c.vertices, atol=1e-9)
    assert np.allclose(np.abs(seg.turning_angles), math.radians(6), atol=1e-10)


def test_turning_angles_within_half_degree_under_noise():
    """0.05 mm noise on 20 mm faces sampled every 0.33 mm (a 0.25 px-like level):
    the angle standard error is ~0.2 deg; all 9 must be within 0.5 deg over 20 seeds
    at the median, and the reported std must be honest (|err| < 4 std)."""
    errs = []
    for seed in range(20):
        c = kinked_crease(9, 20.0, math.radians(8), samples_per_segment=60, noise=0.05,
                          rng=np.random.default_rng(seed))
        seg = segment_polyline(c.points, 10)
        e = np.abs(np.abs(seg.turning_angles) - math.radians(8))
        assert np.all(e < 4 * seg.turning_angle_std + 1e-6)
        errs.append(np.degrees(e))
    assert np.median(np.concatenate(errs)) < 0.5


@pytest.mark.parametrize("N", [3, 9, 15])
def test_detect_vertices_finds_the_count(N):
    c = kinked_crease(N, 14.3, math.radians(7), samples_per_segment=40, noise=0.02,
                      rng=np.random.default_rng(N))
    seg = detect_vertices(c.points)
    assert len(seg.vertices) == N


def test_detect_vertices_on_a_straight_line_finds_none():
    rng = np.random.default_rng(2)
    P = np.column_stack([np.linspace(0, 100, 400), 0.02 * rng.standard_normal(400)])
    assert len(detect_vertices(P).vertices) == 0


def test_too_few_points_raise():
    with pytest.raises(ValueError, match="too few"):
        segment_polyline(np.zeros((5, 2)) + np.arange(5)[:, None], 4)


def test_kappa_bad_args():
    with pytest.raises(ValueError):
        kappa_discrete([0.1], 0, 1.0)


def test_even_sampling_weights_every_length_alike():
    """Two straight pieces of 10 and 20 mm, sampled by 200 and by 3 points: the evenly
    resampled points are equally spaced, keep both ends, lie on the pieces, and their mean
    is the polyline's length-weighted centroid (analytic), which the raw points miss."""
    from accordion.polyline import even_sampling

    a = np.column_stack([np.linspace(0, 10, 200, endpoint=False), np.zeros(200)])
    b = np.column_stack([np.full(3, 10.0), np.linspace(0, 20, 3)])
    P = np.vstack([a, b])
    E = even_sampling(P)
    step = np.linalg.norm(np.diff(E, axis=0), axis=1)
    # equal in arc length; only the step across the corner is a shorter chord
    assert (np.abs(step - np.median(step)) > 1e-9 * np.median(step)).sum() <= 1
    assert np.allclose(E[0], P[0]) and np.allclose(E[-1], P[-1])
    assert np.all((np.abs(E[:, 1]) < 1e-12) | (np.abs(E[:, 0] - 10) < 1e-12))
    centroid = (10 * np.array([5.0, 0.0]) + 20 * np.array([10.0, 10.0])) / 30
    assert np.allclose(E.mean(axis=0), centroid, atol=0.05)  # discretisation: ~step / 2
    assert np.linalg.norm(P.mean(axis=0) - centroid) > 3.0


def test_known_breaks_give_the_search_result_and_bad_ones_are_refused():
    from accordion.polyline import segmentation_from_breaks

    c = kinked_crease(7, 12.0, math.radians(8.0), noise=0.01, rng=np.random.default_rng(2))
    found = segment_polyline(c.points, 8)
    known = segmentation_from_breaks(found.points, found.breaks)
    np.testing.assert_allclose(known.turning_angles, found.turning_angles, rtol=0, atol=1e-12)
    np.testing.assert_allclose(known.vertices, found.vertices, rtol=0, atol=1e-12)
    n = len(c.points)
    for bad in ([0, 5], [1, n], [0, 2, n], [0, 40, 30, n], [[0, 40], [45, n]], [[0, 40], [30, 35], [36, n]]):
        with pytest.raises(ValueError):
            segmentation_from_breaks(c.points, bad)
    # pieces as [start, stop) pairs, neighbours sharing the point at a kink
    b = found.breaks
    shared = segmentation_from_breaks(found.points, np.column_stack([b[:-1], np.append(b[1:-1] + 1, b[-1])]))
    np.testing.assert_allclose(shared.turning_angles, found.turning_angles, rtol=0, atol=math.radians(0.2))


def test_known_breaks_place_the_kinks_where_bent_pieces_mislead_the_search():
    """Six pieces that each bow by 0.4 mm (faces bending next to the crease) and turn by 3 deg
    at their kinks, mirror-symmetric: with the breaks known the turning angles come out
    symmetric, 3 deg, and the kinks where they are (the free search of six lines on this
    curve finds 1.5, 3.3, 3.0, 3.0, 3.9 deg, measured 2026-12-14)."""
    from accordion.polyline import segmentation_from_breaks

    per, w, bow = 60, 10.0, 0.4
    heading = np.radians(3.0) * (np.arange(6) - 2.5)
    corners = np.vstack([[0.0, 0.0], np.cumsum(w * np.column_stack([np.cos(heading), np.sin(heading)]), axis=0)])
    pts = []
    t = ((np.arange(per) + 0.5) / per)[:, None]  # the same samples on every piece: a symmetric curve
    for i in range(6):
        d = corners[i + 1] - corners[i]
        nrm = np.array([-d[1], d[0]]) / np.linalg.norm(d)
        pts.append(corners[i] + t * d + bow * 4 * t * (1 - t) * nrm)
    P = np.vstack(pts)
    seg = segmentation_from_breaks(P, [*range(0, 6 * per, per), len(P)])
    np.testing.assert_allclose(seg.turning_angles, seg.turning_angles[::-1], rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.degrees(seg.turning_angles), 3.0, rtol=0, atol=0.01)
    # each kink lies within the bow of its true corner
    assert np.max(np.linalg.norm(seg.vertices - corners[1:-1], axis=1)) < 2 * bow


@pytest.mark.parametrize("dim", [2, 3])
def test_tls_line_residual_is_the_sum_of_squared_distances(dim):
    """Points off a known line by known perpendicular offsets (zero-mean in each direction
    across it, orthogonal to the position along it, so the line stays the TLS line): the
    residual is the sum of their squared distances - in 3D both directions across the line
    count (the second singular value alone gave the first direction's share only)."""
    from accordion.polyline import tls_line

    rng = np.random.default_rng(3)
    n = 41
    u = np.linspace(-5.0, 5.0, n)
    basis = np.linalg.qr(rng.normal(size=(dim, dim)))[0]
    d, across = basis[:, 0], basis[:, 1:]
    off = rng.normal(scale=0.05, size=(n, dim - 1))
    # make the offsets exactly zero-mean and uncorrelated with u
    X = np.column_stack([np.ones(n), u])
    off -= X @ np.linalg.lstsq(X, off, rcond=None)[0]
    c0 = np.array([1.0, -2.0, 0.5][:dim])
    Q = c0 + np.outer(u, d) + off @ across.T
    c, dd, rss = tls_line(Q)
    assert rss == pytest.approx(float(np.sum(off**2)), rel=1e-9)
    assert abs(dd @ d) == pytest.approx(1.0, abs=1e-6)
    assert np.allclose(c, c0, atol=1e-12)
