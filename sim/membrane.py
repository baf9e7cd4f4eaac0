"""Membrane (stretching) energy of constant-strain triangles, St Venant-Kirchhoff law.

Each triangle has the deformation gradient F = [x1 - x0, x2 - x0] Dm^-1 (3 x 2), the
Green-Lagrange strain E = (F^T F - I) / 2 and, in plane stress, the energy
W = A t (mu E:E + lambda/2 tr(E)^2) with lambda = E nu / (1 - nu^2), mu = E / 2(1 + nu)
(e.g. Bonet & Wood, Nonlinear Continuum Mechanics for FEA, 2nd ed., section 6.4; the
plane-stress lambda is the 2-D reduction of the isotropic law).  It is exact for rigid
motions (zero energy and force) and reduces to linear isotropic elasticity at small strain.

Energy, gradient and Hessian are evaluated one triangle per iteration by the numba kernel
sim._kernels.membrane_kernel (until 2026-12-12 numpy einsums: the same numbers to 3e-16,
3.8x slower on the N=13 l=60 medium mesh).

Units: lengths mm, moduli MPa, energies N mm.
"""

from __future__ import annotations

import numpy as np

from accordion._numba import call_sized

from ._kernels import membrane_kernel

#: fewest triangles for a parallel kernel call, by derivative order (where one thread needs
#: ~2 ms: 0.02-0.05 / 0.47 us per triangle at order 0 / 2, measured 2026-12-13;
#: accordion._numba.call_sized)
PARALLEL_MIN = {0: 50000, 1: 10000, 2: 4000}

__all__ = ["lame_plane_stress", "rest_shape", "membrane_energy"]


def lame_plane_stress(E: float, nu: float) -> tuple[float, float]:
    """Plane-stress Lame parameters (lambda, mu), MPa."""
    return E * nu / (1.0 - nu**2), E / (2.0 * (1.0 + nu))


def rest_shape(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Shape-function gradients and areas of flat rest triangles.

    Parameters
    ----------
    vertices : (n, 3) float ndarray, mm
        Rest positions; only x and y are used (the rest sheet is flat).
    faces : (m, 3) int ndarray

    Returns
    -------
    G : (m, 3, 2) float ndarray, 1/mm
        d(F)/d(x_node): F_ia = sum_n x_ni G_na.
    area : (m,) float ndarray, mm^2
    """
    P = vertices[faces][:, :, :2]
    Dm = np.stack([P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]], axis=2)  # (m, 2, 2) columns
    det = Dm[:, 0, 0] * Dm[:, 1, 1] - Dm[:, 0, 1] * Dm[:, 1, 0]
    if np.any(det <= 0):
        raise ValueError("rest triangles must be non-degenerate and counter-clockwise")
    inv = np.linalg.inv(Dm)
    S = np.array([[-1.0, -1.0], [1.0, 0.0], [0.0, 1.0]])
    G = np.einsum("nb,mba->mna", S, inv)
    return G, 0.5 * det


def membrane_energy(x: np.ndarray, faces: np.ndarray, G: np.ndarray, area: np.ndarray,
                    E: float, nu: float, t: float, order: int = 2):
    """St Venant-Kirchhoff membrane energy per triangle and its derivatives.

    Parameters
    ----------
    x : (n, 3) float ndarray, mm
        Current positions.
    faces : (m, 3) int ndarray
    G, area : from :func:`rest_shape`
    E : float, MPa
    nu : float
    t : float, mm
    order : {0, 1, 2}
        0 energy only, 1 with gradient, 2 with Hessian.

    Returns
    -------
    energy : (m,) float ndarray, N mm
    grad : (m, 9) float ndarray, N (node-major: x0, y0, z0, x1, ...) or None
    hess : (m, 9, 9) float ndarray, N/mm, or None
    """
    lam, mu = lame_plane_stress(E, nu)
    e, g, H = call_sized(membrane_kernel, len(faces), PARALLEL_MIN[int(order)],
                         np.ascontiguousarray(x, float), np.ascontiguousarray(faces, np.int64),
                         np.ascontiguousarray(G, float), np.ascontiguousarray(area, float),
                         float(lam), float(mu), float(t), int(order))
    return e, (g if order >= 1 else None), (H if order >= 2 else None)
