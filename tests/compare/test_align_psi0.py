import math

import numpy as np
import pytest

from accordion.synthetic import kinked_crease, rotation_matrix
from compare.align import align_curves, umeyama
from compare.psi0 import fit_psi0


def test_umeyama_recovers_similarity():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(50, 3))
    R = rotation_matrix([1, 2, 3], 0.7)
    B = 2.5 * A @ R.T + [1, -2, 3]
    T = umeyama(A, B)
    assert T.s == pytest.approx(2.5) and np.allclose(T.R, R) and np.allclose(T.apply(A), B)
    T2 = umeyama(A, A @ R.T, scale=False)
    assert T2.s == 1.0 and np.allclose(T2.R, R)


def test_align_curves_3d_sim_to_2d_photo():
    c3 = kinked_crease(9, 14.0, math.radians(8), dim=3, rotation=rotation_matrix([0.2, 1, 0.4], 1.1))
    c2 = kinked_crease(9, 14.0, math.radians(8))
    # photo: y down, 6 px/mm, shifted, and traversed the other way
    photo = (c2.points * [6, -6] + [800, 500])[::-1]
    al = align_curves(c3.points, photo)
    assert al.rms < 1e-6 * 800
    assert al.transform.s == pytest.approx(6.0, rel=1e-6)


def test_align_curves_residual_shows_a_difference():
    a = kinked_crease(9, 14.0, math.radians(8)).points
    b = kinked_crease(9, 14.0, math.radians(6)).points
    al = align_curves(a, b, scale=False)
    assert al.rms > 0.3  # different curvatures do not align


def test_fit_psi0_monotone_model_and_interval():
    # A monotone curvature model k(psi) = 0.02 (180 - psi) / 90 (1/mm).
    def k(psi):
        return 0.02 * (180 - psi) / 90

    fit = fit_psi0(k, k(120.0), (k(125.0), k(115.0)))
    assert fit and fit.psi0_deg == pytest.approx(120.0, abs=0.1)
    lo, hi = fit.psi0_ci95_deg
    assert lo == pytest.approx(115.0, abs=0.1) and hi == pytest.approx(125.0, abs=0.1)
    assert len(fit.evaluations) < 40


def test_fit_psi0_refuses_a_jump_between_equilibria_next_to_the_root():
    """The outside check's case (2026-12-13): a smooth k(Psi0) but one simulation on
    another branch (R = 37 mm between ~62 mm neighbours at 92 deg).  The grid 80..100
    then has its only sign change at the jump, and Brent returned the jump (94.2 deg with
    a 0.03 deg interval) instead of the root near 89.7: now refused."""
    def smooth(psi):
        return 0.016 - 1.5e-4 * (psi - 88.0)

    def k(psi):
        return 1 / 37.4 if 91.0 <= psi <= 93.0 else smooth(psi)

    target = smooth(89.7)
    assert fit_psi0(smooth, target, lo_deg=80, hi_deg=100).psi0_deg == pytest.approx(89.7, abs=0.1)
    fit = fit_psi0(k, target, lo_deg=80, hi_deg=100)
    assert not fit and "against its trend" in fit.message
    # a range whose grid points are not 6-decimal numbers (the cache rounds its keys)
    fit = fit_psi0(smooth, target, lo_deg=80.1234567891, hi_deg=99.987654321)
    assert fit.psi0_deg == pytest.approx(89.7, abs=0.1)


def test_fit_psi0_refuses_several_roots():
    fit = fit_psi0(lambda p: 0.01 + 0.002 * math.sin(math.radians(4 * p)), 0.01, lo_deg=60, hi_deg=175,
                   n_grid=12)
    assert not fit and "several rest angles" in fit.message


def test_fit_psi0_out_of_range_fails():
    fit = fit_psi0(lambda p: 0.01, 0.5)
    assert not fit and "outside" in fit.message


def test_align_scan_recovers_a_rigid_motion():
    """A 'scan' made of points on a simulated-like folded sheet in a random pose, with
    0.02 mm noise: ICP after the crease initialisation lands at the noise level."""
    import trimesh

    from accordion.synthetic import ideal_accordion_mesh
    from compare.align import align_scan

    acc = ideal_accordion_mesh(9, 14.3, 40.0, math.radians(7))
    mesh = trimesh.Trimesh(acc.vertices, acc.faces, process=False)
    pts, _ = trimesh.sample.sample_surface(mesh, 40000, seed=3)
    rng = np.random.default_rng(4)
    R = rotation_matrix(rng.normal(size=3), 1.3)
    t = np.array([30.0, -20.0, 5.0])
    scan = (pts + 0.02 * rng.standard_normal(pts.shape)) @ R.T + t
    crease = acc.crease.points @ R.T + t
    out = align_scan(acc.vertices, acc.faces, acc.crease.points, scan, crease)
    assert out["rms_mm"] < 0.05  # noise 0.02 mm; sampling of the surface adds a little
    M = np.array(out["transform"])
    assert np.allclose(M[:3, :3], R, atol=2e-3) and np.allclose(M[:3, 3], t, atol=0.1)
