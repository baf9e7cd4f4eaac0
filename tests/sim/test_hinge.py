"""Fold angle of a hinge: sign convention, exact gradient and Hessian (finite differences),
rigid-motion invariance."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sim.hinge import fold_angle, fold_angle_derivatives, hinge_energy

# central differences with step 1e-6 on O(1) coordinates: truncation ~1e-12, roundoff
# ~1e-16/1e-6 = 1e-10 relative; 1e-7 leaves two orders of margin.
FD_TOL = 1e-7


def _random_hinges(n, seed):
    rng = np.random.default_rng(seed)
    return [rng.normal(size=(n, 3)) for _ in range(4)]


def test_valley_positive_mountain_negative():
    a = 0.3
    x0, x1 = np.array([[0, 0, 0.0]]), np.array([[1, 0, 0.0]])
    up2 = np.array([[0.5, np.cos(a), np.sin(a)]])
    up3 = np.array([[0.5, -np.cos(a), np.sin(a)]])
    assert fold_angle(x0, x1, up2, up3)[0] == pytest.approx(2 * a, abs=1e-14)
    down2, down3 = up2 * [1, 1, -1], up3 * [1, 1, -1]
    assert fold_angle(x0, x1, down2, down3)[0] == pytest.approx(-2 * a, abs=1e-14)
    flat = fold_angle(x0, x1, np.array([[0.3, 1, 0.0]]), np.array([[0.8, -2, 0.0]]))
    assert flat[0] == pytest.approx(0.0, abs=1e-15)


def test_gradient_and_hessian_match_finite_differences():
    X = _random_hinges(20, 0)
    phi, g, H = fold_angle_derivatives(*X)
    eps = 1e-6
    for q in range(12):
        Xp = [x.copy() for x in X]
        Xm = [x.copy() for x in X]
        Xp[q // 3][:, q % 3] += eps
        Xm[q // 3][:, q % 3] -= eps
        gfd = (fold_angle(*Xp) - fold_angle(*Xm)) / (2 * eps)
        gp = fold_angle_derivatives(*Xp, hessian=False)[1]
        gm = fold_angle_derivatives(*Xm, hessian=False)[1]
        Hfd = (gp - gm) / (2 * eps)
        np.testing.assert_allclose(g[:, q], gfd, atol=FD_TOL * np.abs(g).max())
        np.testing.assert_allclose(H[:, q, :], Hfd, atol=FD_TOL * np.abs(H).max())


def test_rigid_motion_invariance():
    X = _random_hinges(10, 1)
    R = Rotation.from_rotvec([0.3, -1.1, 0.7]).as_matrix()
    t = np.array([5.0, -2.0, 3.0])
    phi = fold_angle(*X)
    phi2, g, _ = fold_angle_derivatives(*[x @ R.T + t for x in X])
    np.testing.assert_allclose(phi2, phi, atol=1e-12)
    # translations do not change phi: the gradient sums to zero over the four nodes
    np.testing.assert_allclose(g.reshape(-1, 4, 3).sum(axis=1), 0.0, atol=1e-10)


def test_hinge_energy_zero_and_stationary_at_rest():
    X = _random_hinges(5, 2)
    dat = fold_angle_derivatives(*X)
    e, g, _ = hinge_energy(dat, np.full(5, 2.0), dat[0])
    np.testing.assert_allclose(e, 0.0, atol=1e-15)
    np.testing.assert_allclose(g, 0.0, atol=1e-15)
