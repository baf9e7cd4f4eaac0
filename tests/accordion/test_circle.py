"""Circle fits against analytic truth.

Tolerances:
* noise-free: relative error < 1e-9 (LM converges to machine precision; the
  limit is the conditioning of the normalised problem, ~1e-13 measured);
* noisy: the fit's own 95% interval must cover the truth in >= 87% of 60 seeded
  trials per cell (binomial 3-sigma band around 95% for 60 trials is ~[0.87, 1]);
  where the curvature is poorly resolved (k_std/|k| > 0.1, the bootstrap regime)
  the measured coverage is ~90% (300 trials, 10 deg arc, noise 0.5% of R: 0.89-0.93
  over three seeds), so there the bound is 78% (3 sigma below 90%);
  the bias of the curvature must be below 3 standard errors of the mean plus 1e-3
  relative (geometric fits are unbiased to first order);
* the issue's anchor: 0.5% noise on a 90 degree arc gives a median error < 0.5%.
"""

import math

import numpy as np
import pytest

from accordion.circle import fit_circle
from accordion.synthetic import arc_points

R = 300.0
ARCS = [10, 20, 45, 90, 180, 270, 360]


@pytest.mark.parametrize("arc", ARCS)
@pytest.mark.parametrize("method", ["geometric", "hyper", "taubin", "pratt", "kasa"])
def test_noise_free_exact(arc, method):
    P, _ = arc_points(R, arc, 100, center=(12.0, -40.0), start_deg=33.0)
    fit = fit_circle(P, method)
    assert fit
    assert abs(fit.radius - R) / R < 1e-9
    assert np.allclose(fit.center, (12.0, -40.0), atol=1e-7 * R)
    assert fit.arc_angle_deg == pytest.approx(arc if arc < 360 else 360 * 99 / 100, abs=1e-6)


@pytest.mark.parametrize("arc", ARCS)
def test_noise_free_with_outliers_ransac_exact(arc):
    rng = np.random.default_rng(arc)
    P, out = arc_points(R, arc, 200, outlier_fraction=0.1, rng=rng)
    fit = fit_circle(P, robust="ransac")
    assert fit
    assert abs(fit.radius - R) / R < 1e-9
    assert np.array_equal(fit.inliers, ~out)


@pytest.mark.parametrize("arc", ARCS)
@pytest.mark.parametrize("noise_frac", [0.001, 0.005, 0.02])
def test_interval_covers_truth_and_no_bias(arc, noise_frac):
    rng = np.random.default_rng(int(arc * 1000 + noise_frac * 1e5))
    trials = 60
    covered, ks, sds = 0, [], []
    for _ in range(trials):
        P, _ = arc_points(R, arc, 200, noise=noise_frac * R, rng=rng, start_deg=rng.uniform(0, 360))
        fit = fit_circle(P)
        assert fit
        towards = -fit.mid  # the true centre is the origin
        lo, hi = fit.signed_curvature_ci95(towards)
        covered += lo <= 1 / R <= hi
        ks.append(fit.signed_curvature(towards))
        sds.append(fit.k_std)
    cov = covered / trials
    floor = 0.78 if np.median(sds) > 0.1 / R else 0.87
    assert floor <= cov <= 1.0, f"95% interval covered the truth in {cov:.0%} of trials"
    ks = np.array(ks)
    sem = np.std(ks) / math.sqrt(trials)
    assert abs(ks.mean() - 1 / R) < 3 * sem + 1e-3 / R


def test_anchor_half_percent_noise_quarter_circle():
    rng = np.random.default_rng(7)
    errs = []
    for _ in range(200):
        P, _ = arc_points(R, 90, 200, noise=0.005 * R, rng=rng)
        errs.append(abs(fit_circle(P).radius - R) / R)
    assert np.median(errs) < 0.005


@pytest.mark.parametrize("arc", [20, 45, 90, 180])
def test_outliers_ransac_matches_clean_accuracy(arc):
    """10% one-sided outliers (3-20% of R): RANSAC + geometric refit keeps the
    median error within 2x the clean fit's plus 0.2%; the plain fit is pulled away."""
    rng = np.random.default_rng(arc + 1)
    e_clean, e_rob, e_plain = [], [], []
    for _ in range(40):
        kw = dict(noise=0.5, start_deg=rng.uniform(0, 360))
        seed = int(rng.integers(1 << 30))
        P0, _ = arc_points(R, arc, 200, rng=np.random.default_rng(seed), **kw)
        P, _ = arc_points(R, arc, 200, outlier_fraction=0.1, outlier_range=(0.03 * R, 0.2 * R),
                          rng=np.random.default_rng(seed), **kw)
        e_clean.append(abs(fit_circle(P0).radius / R - 1))
        e_rob.append(abs(fit_circle(P, robust="ransac").radius / R - 1))
        e_plain.append(abs(fit_circle(P).radius / R - 1))
    assert np.median(e_rob) < 2 * np.median(e_clean) + 0.002
    assert np.median(e_plain) > np.median(e_rob)


@pytest.mark.parametrize("arc", [45, 90, 180])
def test_cauchy_m_estimator_with_outliers(arc):
    rng = np.random.default_rng(arc + 2)
    errs = []
    for _ in range(30):
        P, _ = arc_points(R, arc, 200, noise=0.5, outlier_fraction=0.1,
                          outlier_range=(0.03 * R, 0.2 * R), rng=rng)
        errs.append(abs(fit_circle(P, robust="cauchy").radius / R - 1))
    assert np.median(errs) < 0.02


def test_straight_line_gives_small_curvature_and_open_interval():
    rng = np.random.default_rng(3)
    x = np.linspace(0, 100, 300)
    P = np.column_stack([x, 0.2 * rng.standard_normal(x.size)])
    fit = fit_circle(P)
    assert fit
    lo, hi = fit.curvature_ci95
    assert lo < 0 < hi
    assert fit.radius_ci95[1] == math.inf
    assert abs(fit.k) < 5 * fit.k_std
    assert fit.warnings and "short arc" in fit.warnings[0]


def test_exactly_straight_line():
    P = np.column_stack([np.linspace(0, 10, 50), np.full(50, 2.0)])
    fit = fit_circle(P)
    assert fit
    assert abs(fit.k) < 1e-12
    assert fit.radius > 1e11


def test_near_straight_crease_stable_curvature():
    """R = 1e4 x the crease length: the curvature interval contains the truth and
    the radius interval is open, instead of a wild R."""
    rng = np.random.default_rng(11)
    Rbig = 1e6
    P, _ = arc_points(Rbig, math.degrees(100 / Rbig), 200, noise=0.1, rng=rng)
    fit = fit_circle(P)
    lo, hi = fit.curvature_ci95
    assert lo <= 1 / Rbig <= hi
    assert fit.radius_ci95[1] == math.inf
    assert abs(fit.k) < 1e-3  # |k| at most a few sd (sd ~ 2e-4 here)


def test_signed_curvature_convention():
    P, _ = arc_points(100, 90, 50, start_deg=90)  # arch: top of a circle centred at 0
    fit = fit_circle(P)
    assert fit.signed_curvature([0, -1]) == pytest.approx(0.01)
    assert fit.signed_curvature([0, 1]) == pytest.approx(-0.01)


def test_residuals_are_orthogonal_distances():
    rng = np.random.default_rng(5)
    P, _ = arc_points(R, 120, 300, noise=2.0, rng=rng)
    fit = fit_circle(P)
    d = np.hypot(*(P - fit.center).T) - fit.radius
    assert np.allclose(fit.residuals(P), d, atol=1e-9)
    assert fit.rms == pytest.approx(np.sqrt(np.mean(d**2)), rel=1e-9)


def test_invariance_rigid_motion_and_scale():
    rng = np.random.default_rng(9)
    P, _ = arc_points(R, 60, 100, noise=1.0, rng=rng)
    f0 = fit_circle(P)
    c, s = math.cos(0.7), math.sin(0.7)
    Q = 2.5 * P @ np.array([[c, -s], [s, c]]).T + [1e3, -4e2]
    f1 = fit_circle(Q)
    assert f1.radius == pytest.approx(2.5 * f0.radius, rel=1e-8)
    assert f1.k_std == pytest.approx(f0.k_std / 2.5, rel=1e-6)


@pytest.mark.parametrize("bad", [np.zeros((2, 2)), np.ones((10, 2)), np.array([[0, 0], [1, np.nan], [2, 0]])])
def test_failures_are_falsy_results(bad):
    fit = fit_circle(bad)
    assert not fit
    assert fit.message


def test_shape_errors_raise():
    with pytest.raises(ValueError, match=r"\(n, 2\)"):
        fit_circle(np.zeros((5, 3)))
    with pytest.raises(ValueError, match="method"):
        fit_circle(np.zeros((5, 2)), method="nope")
