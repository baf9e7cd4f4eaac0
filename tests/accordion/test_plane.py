import numpy as np
import pytest

from accordion.plane import fit_plane
from accordion.synthetic import rotation_matrix


def test_recovers_known_normal_under_noise():
    rng = np.random.default_rng(0)
    n_true = np.array([1.0, -2.0, 0.5])
    n_true /= np.linalg.norm(n_true)
    u = np.cross(n_true, [0, 0, 1.0])
    u /= np.linalg.norm(u)
    v = np.cross(n_true, u)
    ab = rng.uniform(-50, 50, (500, 2))
    P = 10 + ab[:, :1] * u + ab[:, 1:] * v + 0.05 * rng.standard_normal((500, 1)) * n_true
    pl = fit_plane(P)
    # angular error ~ sigma / (spread * sqrt(n)) ~ 0.05 / (29 * 22) ~ 1e-4 rad
    assert abs(abs(pl.normal @ n_true) - 1) < 1e-6
    assert pl.rms == pytest.approx(0.05, rel=0.1)
    assert np.allclose(np.cross(*pl.basis), pl.normal)


def test_project_lift_roundtrip_and_exact_plane():
    rng = np.random.default_rng(1)
    Rm = rotation_matrix([0.3, 1, -0.2], 0.8)
    P = np.column_stack([rng.uniform(-5, 5, (50, 2)), np.zeros(50)]) @ Rm.T + [1, 2, 3]
    pl = fit_plane(P)
    assert pl.rms < 1e-12
    assert np.allclose(pl.lift(pl.project(P)), P, atol=1e-12)
    assert abs(abs(pl.normal @ (Rm @ [0, 0, 1])) - 1) < 1e-12


@pytest.mark.parametrize("bad,msg", [(np.zeros((2, 3)), "at least 3"), (np.zeros((5, 2)), r"\(n, 3\)"),
                                     (np.outer(np.arange(5.0), [1, 2, 3]), "collinear")])
def test_bad_input(bad, msg):
    with pytest.raises(ValueError, match=msg):
        fit_plane(bad)
