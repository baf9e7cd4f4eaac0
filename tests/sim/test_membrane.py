"""StVK constant-strain triangles: finite differences, rigid motions, small-strain limit."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sim.membrane import lame_plane_stress, membrane_energy, rest_shape
from sim.mesh import grid_mesh

E, NU, T = 4000.0, 0.4, 0.1


@pytest.fixture
def plate():
    X, F = grid_mesh(np.linspace(0, 3, 4), np.linspace(0, 2, 3), "diagonal")
    G, A = rest_shape(X, F)
    return X, F, G, A


def _total(x, F, G, A, order=2):
    e, g, H = membrane_energy(x, F, G, A, E, NU, T, order)
    return e.sum(), g, H


def test_fd_gradient_and_hessian(plate):
    X, F, G, A = plate
    rng = np.random.default_rng(0)
    x = X + 0.1 * rng.normal(size=X.shape)
    _, g, H = membrane_energy(x, F, G, A, E, NU, T, 2)
    eps = 1e-6
    for q in range(9):
        n, i = divmod(q, 3)
        for tri in range(len(F)):
            xp, xm = x.copy(), x.copy()
            xp[F[tri, n], i] += eps
            xm[F[tri, n], i] -= eps
            ep, gp, _ = membrane_energy(xp, F[tri:tri + 1], G[tri:tri + 1], A[tri:tri + 1], E, NU, T, 1)
            em, gm, _ = membrane_energy(xm, F[tri:tri + 1], G[tri:tri + 1], A[tri:tri + 1], E, NU, T, 1)
            fd = (ep[0] - em[0]) / (2 * eps)
            assert fd == pytest.approx(g[tri, q], rel=1e-6, abs=1e-6 * np.abs(g).max())
            np.testing.assert_allclose((gp[0] - gm[0]) / (2 * eps), H[tri, q], atol=1e-6 * np.abs(H).max())


def test_rigid_motion_has_no_energy_or_force(plate):
    X, F, G, A = plate
    R = Rotation.from_rotvec([0.4, 1.0, -0.3]).as_matrix()
    e, g, _ = membrane_energy(X @ R.T + [1.0, 2.0, 3.0], F, G, A, E, NU, T, 1)
    assert np.abs(e).max() < 1e-20
    assert np.abs(g).max() < 1e-9


def test_small_uniaxial_strain_matches_linear_elasticity(plate):
    X, F, G, A = plate
    eps = 1e-5
    # plane stress, e_xx = eps, e_yy = -nu eps (free lateral contraction): energy E eps^2/2 per volume
    x = X * [1 + eps, 1 - NU * eps, 1]
    e, _, _ = membrane_energy(x, F, G, A, E, NU, T, 0)
    expected = 0.5 * E * eps**2 * A.sum() * T
    assert e.sum() == pytest.approx(expected, rel=1e-4)  # O(eps) nonlinear terms of Green strain
    lam, mu = lame_plane_stress(E, NU)
    assert lam + 2 * mu == pytest.approx(E / (1 - NU**2))
