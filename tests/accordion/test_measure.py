import dataclasses
import math

import numpy as np
import pytest

from accordion.measure import measure_crease
from accordion.synthetic import kinked_crease, rotation_matrix


def _crease3d(seed=0, noise=0.01, phi=0.10471975511965977, N=13, w=14.3):  # 6 deg
    rng = np.random.default_rng(seed)
    Rm = rotation_matrix(rng.normal(size=3), rng.uniform(0, math.pi))
    return kinked_crease(N, w, phi, samples_per_segment=60, noise=noise, dim=3, rotation=Rm,
                         offset=rng.uniform(-100, 100, 3), rng=rng)


def test_3d_crease_paper_measurement():
    c = _crease3d()
    m = measure_crease(c.points, N=c.N, w=c.w, towards=c.towards)
    assert m
    assert abs(abs(m.plane.normal @ c.normal) - 1) < 1e-5
    # Dense fit lands near R_v (1 - phi^2/12) (research note); vertex circle gives R_v.
    assert m.R == pytest.approx(c.R_vertex * (1 - c.phi**2 / 12), rel=2e-3)
    assert m.R_vertex == pytest.approx(c.R_vertex, rel=2e-3)
    assert m.curvature > 0  # arch: centre on the free-edge side
    assert np.allclose(m.turning_angles, c.phi, atol=math.radians(0.2))
    assert m.kappa_discrete == pytest.approx(c.kappa_discrete, rel=0.02)
    assert m.R_ci95[0] <= m.R <= m.R_ci95[1]


def test_sign_follows_towards():
    c = _crease3d(seed=3)
    up = measure_crease(c.points, N=c.N, w=c.w, towards=-c.towards)
    down = measure_crease(c.points, N=c.N, w=c.w, towards=c.towards)
    assert up.curvature == pytest.approx(-down.curvature)
    assert np.allclose(up.turning_angles, -down.turning_angles)
    assert up.kappa_discrete == pytest.approx(-down.kappa_discrete)


def test_straight_crease_small_curvature_not_wild_R():
    rng = np.random.default_rng(4)
    c = kinked_crease(9, 20.0, 0.0, noise=0.02, rng=rng)
    m = measure_crease(c.points, N=9, w=20.0, towards=[0, -1])
    lo, hi = m.curvature_ci95
    assert lo < 0 < hi
    assert m.R_ci95[1] == math.inf
    assert any("short arc" in x for x in m.warnings)


def test_to_dict_units_and_keys():
    c = _crease3d(seed=5)
    m = measure_crease(c.points, N=c.N, w=c.w, towards=c.towards)
    d_mm = m.to_dict("mm")
    d_px = m.to_dict("px", scale=10.0)
    assert d_px["R_px"] == pytest.approx(10 * d_mm["R_mm"])
    assert d_px["curvature_per_px"] == pytest.approx(d_mm["curvature_per_mm"] / 10)
    assert d_mm["kappa_discrete_per_mm"] == d_px["kappa_discrete_per_mm"]
    assert len(d_mm["turning_angles_deg"]) == c.N


def test_failure_is_falsy():
    m = measure_crease(np.zeros((2, 2)))
    assert not m and "too few" in m.message
    with pytest.raises(ValueError):
        measure_crease(np.zeros((5, 4)))


def test_straight_crease_reports_null_R():
    c = kinked_crease(9, 20.0, 0.0)  # exactly straight
    m = measure_crease(c.points, N=9, w=20.0, towards=[0, -1])
    assert m.straight
    d = m.to_dict("mm")
    assert d["R_mm"] is None and abs(d["curvature_per_mm"]) < 1e-12
    curved = measure_crease(kinked_crease(9, 20.0, 0.1).points, N=9, w=20.0)
    assert not curved.straight and curved.to_dict("mm")["R_mm"] > 0


def test_correlated_points_widen_the_interval_not_the_estimate():
    """The same arc given as 50 independent points and as those points resampled 10x
    (correlation length = the original spacing): without the correction the resampled
    interval is ~sqrt(10) too narrow; with it, it matches the independent one."""
    from accordion.polyline import resample

    rng = np.random.default_rng(3)
    th = np.linspace(0, 1.0, 50)
    P = 100.0 * np.column_stack([np.cos(th), np.sin(th)]) + rng.normal(0, 0.2, (50, 2))
    ref = measure_crease(P, detect=False)
    Q = resample(P, 500)
    step = float(np.linalg.norm(np.diff(P, axis=0), axis=1).mean())
    naive = measure_crease(Q, detect=False)
    fixed = measure_crease(Q, detect=False, correlation_length=step)
    width = lambda m: m.curvature_ci95[1] - m.curvature_ci95[0]  # noqa: E731
    assert fixed.curvature == pytest.approx(naive.curvature, rel=1e-12)
    assert width(naive) < 0.6 * width(ref)
    assert width(fixed) == pytest.approx(width(ref), rel=0.35)


def test_correlated_points_widen_the_turning_angles_errors_too():
    """Outside check (2026-12-13): a scan's turning angles scattered 7.8-10.7 deg about the
    true 9.56 with standard errors of 0.07-0.1 deg: the crease points are smoothed and
    resampled, and only the curvature's error was widened for that.  The turning angles'
    errors are now widened by the same factor, the angles themselves unchanged."""
    from accordion.polyline import resample

    c = kinked_crease(9, 20.0, 0.1, noise=0.2, rng=np.random.default_rng(4))
    Q = resample(c.points, 10 * len(c.points))
    step = float(np.linalg.norm(np.diff(c.points, axis=0), axis=1).mean())
    naive = measure_crease(Q, N=9, w=20.0)
    fixed = measure_crease(Q, N=9, w=20.0, correlation_length=step)
    assert np.allclose(fixed.turning_angles, naive.turning_angles, rtol=0, atol=1e-12)
    L = float(np.linalg.norm(np.diff(fixed.points_2d, axis=0), axis=1).sum())
    factor = math.sqrt(len(Q) * step / L)
    assert factor > 2.5
    assert np.allclose(fixed.turning_angle_std, factor * naive.turning_angle_std, rtol=1e-9)


def _polyline(turns_deg, w=10.0, per=50, noise=0.0, seed=0):
    """Dense points of N + 1 straight pieces of length w turning by turns_deg at the vertices."""
    heading = np.concatenate([[0.0], np.cumsum(np.radians(turns_deg))])
    corners = np.vstack([[0.0, 0.0], np.cumsum(w * np.column_stack([np.cos(heading), np.sin(heading)]), axis=0)])
    pts = np.vstack([corners[i] + np.linspace(0, 1, per, endpoint=False)[:, None] * (corners[i + 1] - corners[i])
                     for i in range(len(heading))] + [corners[-1:]])
    return pts + np.random.default_rng(seed).normal(0, noise, pts.shape)


def test_a_zigzag_crease_reports_no_circle():
    """The central crease of a simulated N=5 l=60 w=10 t=0.3 state with holes turned by +77,
    -78, +82, -78, +77 deg: folded by its transverse creases, not curved.  A circle through
    it (R = 104.5 mm there) means nothing: R, curvature and R_vertex null, a warning, the
    turning angles and Eq. 1 (a plain sum) still reported."""
    turns = [77.0, -78.0, 82.0, -78.0, 77.0]
    m = measure_crease(_polyline(turns, noise=0.01), N=5, w=10.0)
    assert m and m.zigzag
    assert np.allclose(np.degrees(m.turning_angles) * np.sign(m.turning_angles[0]), turns, atol=0.5)
    d = m.to_dict("mm")
    assert d["crease_zigzag"] is True
    assert d["R_mm"] is None and d["curvature_per_mm"] is None and d["R_vertex_mm"] is None
    assert d["R_mm_ci95"] is None and d["kappa_discrete_per_mm"] is not None
    assert any("zig-zags" in x for x in m.warnings)


@pytest.mark.parametrize("seed", range(6))
def test_curved_and_straight_creases_are_not_zigzags(seed):
    """No false alarm: an arch whose vertices all turn by 6 deg (noise 0.01 mm in 3D), one of
    1 and 6 deg turns, and a straight crease whose noisy turning angles take both signs
    within their errors."""
    c = _crease3d(seed=seed, noise=0.01)
    m = measure_crease(c.points, N=c.N, w=c.w, towards=c.towards)
    assert m and not m.zigzag and m.to_dict()["R_mm"] > 0
    m = measure_crease(_polyline([6.0, 1.0, 6.0, 1.0, 6.0], noise=0.01, seed=seed), N=5, w=10.0)
    assert m and not m.zigzag
    straight = kinked_crease(9, 20.0, 0.0, noise=0.02, rng=np.random.default_rng(seed))
    m = measure_crease(straight.points, N=9, w=20.0, towards=[0, -1])
    assert m and not m.zigzag and m.to_dict()["crease_zigzag"] is False
    # a flat simulated sheet: rounding-level angles of both signs with zero errors (exact lines)
    flat = dataclasses.replace(m, turning_angles=np.array([1e-16, -3e-16, 2e-16]), turning_angle_std=np.zeros(3))
    assert not flat.zigzag and flat.to_dict()["curvature_per_mm"] is not None


def test_a_wide_interval_of_R_is_named():
    """The same arc (R = 50 mm, 40 deg) with 0.01 mm and 0.2 mm of point noise: the first's
    95% interval of R is well within WIDE_R_INTERVAL and no warning names it; the second's
    reaches beyond it and the warning gives the interval."""
    from accordion.measure import WIDE_R_INTERVAL

    t = np.linspace(-0.35, 0.35, 200)
    arc = np.column_stack([50 * np.sin(t), 50 * np.cos(t)])
    rng = np.random.default_rng(4)
    for sigma, wide in ((0.01, False), (0.2, True)):
        m = measure_crease(arc + sigma * rng.standard_normal(arc.shape), correlation_length=2.0)
        reach = max(m.R_ci95[1] - m.R, m.R - m.R_ci95[0]) / m.R
        assert (reach > WIDE_R_INTERVAL) == wide
        named = [x for x in m.warnings if "R is known to" in x]
        assert bool(named) == wide
        if wide:
            assert f"{m.R_ci95[0]:.4g} to {m.R_ci95[1]:.4g}" in named[0]
