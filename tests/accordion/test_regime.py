"""The shared regime numbers (accordion.regime): analytic twist profiles, coplanar tips."""

import math

import numpy as np
import pytest

from accordion.regime import (
    BUCKLING_TOL,
    FACET_CONTRAST,
    decide_regime,
    edge_out_of_plane,
    rotation_profile,
    twist_contrast,
)


def _rotated(angles, axis=(0.3, -0.2, 0.9), start=(1.0, 0.5, 0.1)):
    """Vectors ``start`` (made normal to ``axis``) rotated about ``axis`` by ``angles``."""
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    v = np.asarray(start, float)
    v = v - (v @ k) * k
    return np.array([v * math.cos(a) + np.cross(k, v) * math.sin(a) for a in angles])


def test_rotation_profile_returns_the_rotation_angles():
    angles = np.array([0.0, 0.1, 0.35, 0.8, 1.4, 2.2])
    d = _rotated(angles) * np.array([1, 3, 0.5, 2, 7, 1.1])[:, None]  # any lengths
    assert np.allclose(rotation_profile(d), angles, atol=1e-12)


def test_twist_contrast_of_an_analytic_profile_and_independent_of_sampling():
    # phi(s) = atan(k s): eta = w k / (1 + k^2 s^2), concentrated near s = 0
    k, w, l = 0.2, 10.0, 40.0
    exact = (math.atan(k * w) / w) / ((math.atan(k * l) - math.atan(k * w)) / (l - w))
    uniform = np.linspace(0, l, 2001)
    graded = l * np.linspace(0, 1, 1501) ** 1.7  # denser next to the crease, as a graded mesh
    for s in (uniform, graded):
        assert twist_contrast([(s, np.arctan(k * s))], w) == pytest.approx(exact, rel=1e-4)
    # a uniformly twisted face (phi linear in s) has contrast 1, whatever the sampling
    assert twist_contrast([(graded, 0.03 * graded)], w) == pytest.approx(1.0, rel=1e-12)
    # pooled over two faces: the mean near twist over the mean far twist
    s = uniform
    c = twist_contrast([(s, 0.02 * s), (s, np.arctan(k * s))], w)
    near = 0.5 * (0.02 + math.atan(k * w) / w)
    far = 0.5 * (0.02 + (math.atan(k * l) - math.atan(k * w)) / (l - w))
    assert c == pytest.approx(near / far, rel=1e-4)


def test_twist_contrast_is_none_without_a_far_zone():
    s = np.linspace(0, 8.0, 20)
    assert twist_contrast([(s, 0.1 * s)], 10.0) is None  # the face is shorter than w
    s = np.linspace(0, 30.0, 31)
    assert twist_contrast([(s, np.minimum(s, 10.0))], 10.0) is None  # no rotation beyond w
    assert twist_contrast([], 10.0) is None


def test_edge_out_of_plane_is_the_plane_rms_over_the_length():
    rng = np.random.default_rng(3)
    # 5 tips on a tilted plane: 0; then 2 of them lifted by +-h off the plane
    u, v = rng.standard_normal((2, 5))
    n = np.array([0.2, 0.3, 0.93])
    n /= np.linalg.norm(n)
    e1 = np.cross(n, [1.0, 0, 0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    tips = 20 * (np.outer(u, e1) + np.outer(v, e2)) + np.array([5.0, -3, 7])
    assert edge_out_of_plane(tips, tips[:3], 100.0) == pytest.approx(0.0, abs=1e-12)
    assert edge_out_of_plane(tips[:3], tips[:2], 100.0) == 0.0  # fewer than 4 tips: a plane
    h = 1.5
    lifted = tips + np.outer([0, h, 0, -h, 0], n)
    dev = edge_out_of_plane(lifted, tips[:3], 100.0)
    # the best plane is within that rms of the points: at most sqrt(2 h^2 / 5) / L
    assert 0.5 * math.sqrt(2 * h * h / 5) / 100 < dev <= math.sqrt(2 * h * h / 5) / 100 + 1e-12


def test_decide_regime():
    assert decide_regime([0.001, 2 * BUCKLING_TOL], 1.0)[0] == "III"
    assert decide_regime([0.001, None], 2 * FACET_CONTRAST)[0] == "II"
    assert decide_regime([0.001, 0.002], 0.5 * FACET_CONTRAST)[0] == "I"
    assert decide_regime([0.001, 0.002], None)[0] is None  # faceting not measured
    assert decide_regime([None, None], 1.0)[0] is None  # buckling cannot be excluded
