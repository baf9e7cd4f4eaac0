"""Signed fold angle of a hinge (two triangles sharing an edge), its gradient and Hessian.

Convention (FOLD 1.2, shared/CONVENTIONS.md): the fold angle phi is 0 for a flat hinge,
positive for a valley (the two triangles rotate towards the side of their normals, which
point to +z in the flat sheet), negative for a mountain; the opening angle of a crease is
Psi = pi - |phi|.

The gradient is the closed form of Liu & Paulino (2017), "Nonlinear mechanics of non-rigid
origami: an efficient computational approach", Proc. R. Soc. A 473, 20170348,
doi:10.1098/rspa.2017.0348, Eqs. (A.4)-(A.5); the Hessian is its exact derivative computed
by forward-mode differentiation of that formula (12 directions, one hinge per iteration of
the numba kernel sim._kernels.fold_angle_kernel), checked against finite differences in
``tests/sim/test_hinge.py``.
"""

from __future__ import annotations

import numpy as np

from accordion._numba import call_sized

from ._kernels import fold_angle_kernel

#: fewest hinges for a parallel kernel call, by derivative order (where one thread needs
#: ~2 ms: 0.14-0.27 / 0.4-0.5 us per hinge at order 0 / 2, measured 2026-12-13;
#: accordion._numba.call_sized)
PARALLEL_MIN = {0: 10000, 1: 7000, 2: 5000}

__all__ = ["fold_angle", "fold_angle_derivatives", "hinge_energy"]

SIGMA = -1.0


def fold_angle(x0: np.ndarray, x1: np.ndarray, x2: np.ndarray, x3: np.ndarray) -> np.ndarray:
    """Signed fold angle of hinges.

    Parameters
    ----------
    x0, x1 : (h, 3) float ndarray
        Edge end points.
    x2, x3 : (h, 3) float ndarray
        Opposite vertices of triangles (x0, x1, x2) and (x1, x0, x3).

    Returns
    -------
    (h,) float ndarray, radians in (-pi, pi]: 0 flat, valley positive.
    """
    e = x1 - x0
    nA = np.cross(e, x2 - x0)
    nB = np.cross(x0 - x1, x3 - x1)
    en = e / np.linalg.norm(e, axis=-1, keepdims=True)
    s = np.einsum("ij,ij->i", en, np.cross(nB, nA))
    c = np.einsum("ij,ij->i", nA, nB)
    return np.arctan2(s, c)


def fold_angle_derivatives(x0, x1, x2, x3, hessian: bool = True, gradient: bool = True):
    """Fold angle, gradient and Hessian with respect to (x0, x1, x2, x3).

    Liu & Paulino's theta (pi when flat) has dtheta/dx_i = gi and dtheta/dx_l = -gl
    (x_i = x2, x_l = x3); phi = SIGMA (theta - pi) (the sign is checked by finite
    differences).  Their Eq. (A.5) for the edge nodes is linear in the opposite-vertex
    gradients, so it holds for phi.  Evaluated by the numba kernel
    :func:`sim._kernels.fold_angle_kernel`, which carries every intermediate's derivatives
    along the 12 coordinates to get the exact Hessian (until 2026-12-12 a numpy dual-number
    class did the same: equal to 2e-16, 27x slower on 700 hinges).

    Parameters
    ----------
    x0, x1, x2, x3 : (h, 3) float ndarray
        As in :func:`fold_angle`.
    hessian : bool
        Compute the (h, 12, 12) Hessian (else None).
    gradient : bool
        Compute the gradient (else None, and no Hessian either).

    Returns
    -------
    phi : (h,) float ndarray, radians
    grad : (h, 12) float ndarray or None, 1/mm
        Ordered x0, x1, x2, x3 (3 components each).
    hess : (h, 12, 12) float ndarray or None, 1/mm^2
    """
    X = [np.ascontiguousarray(x, float) for x in (x0, x1, x2, x3)]
    order = 0 if not gradient else (2 if hessian else 1)
    phi, grad, hess = call_sized(fold_angle_kernel, len(X[0]), PARALLEL_MIN[order], *X, SIGMA, order)
    return phi, (grad if order >= 1 else None), (hess if order >= 2 else None)


def hinge_energy(phi_data, stiffness: np.ndarray, rest: np.ndarray, order: int = 2):
    """Energy (K/2)(phi - rest)^2 of hinges and its derivatives.

    Parameters
    ----------
    phi_data : tuple
        ``(phi, grad, hess)`` from :func:`fold_angle_derivatives`.
    stiffness : (h,) float ndarray, N mm / rad^2
    rest : (h,) float ndarray, radians
    order : {0, 1, 2}

    Returns
    -------
    energy : (h,) float ndarray, N mm
    grad : (h, 12) or None
    hess : (h, 12, 12) or None
    """
    phi, g, H = phi_data
    d = phi - rest
    energy = 0.5 * stiffness * d**2
    if order == 0:
        return energy, None, None
    grad = (stiffness * d)[:, None] * g
    if order == 1:
        return energy, grad, None
    hess = stiffness[:, None, None] * (g[:, :, None] * g[:, None, :] + d[:, None, None] * H)
    return energy, grad, hess
