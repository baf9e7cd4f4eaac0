"""Signed fold angle of a hinge (two triangles sharing an edge), its gradient and Hessian.

Convention (FOLD 1.2, shared/CONVENTIONS.md): the fold angle phi is 0 for a flat hinge,
positive for a valley (the two triangles rotate towards the side of their normals, which
point to +z in the flat sheet), negative for a mountain; the opening angle of a crease is
Psi = pi - |phi|.

The gradient is the closed form of Liu & Paulino (2017), "Nonlinear mechanics of non-rigid
origami: an efficient computational approach", Proc. R. Soc. A 473, 20170348,
doi:10.1098/rspa.2017.0348, Eqs. (A.4)-(A.5); the Hessian is its exact derivative computed
by forward-mode differentiation of that formula (a 12-direction dual number, vectorised
over hinges), checked against finite differences in ``tests/sim/test_hinge.py``.
"""

from __future__ import annotations

import numpy as np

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


class _Dual:
    """Values (h, k) with derivatives (h, 12, k) along 12 seed directions."""

    __slots__ = ("v", "d")

    def __init__(self, v, d):
        self.v, self.d = v, d

    def __add__(self, o):
        return _Dual(self.v + o.v, self.d + o.d)

    def __sub__(self, o):
        return _Dual(self.v - o.v, self.d - o.d)

    def __mul__(self, o):
        return _Dual(self.v * o.v, self.d * o.v[:, None, :] + self.v[:, None, :] * o.d)

    def __truediv__(self, o):
        inv = 1.0 / o.v
        return _Dual(self.v * inv, (self.d - (self.v * inv)[:, None, :] * o.d) * inv[:, None, :])

    def scale(self, c):
        """Multiply by a constant: a float or an (h, 1) / (h, k) array."""
        if isinstance(c, np.ndarray) and c.ndim == 2:
            return _Dual(self.v * c, self.d * c[:, None, :])
        return _Dual(self.v * c, self.d * c)


def _dot(a: _Dual, b: _Dual) -> _Dual:
    return _Dual(np.sum(a.v * b.v, axis=-1, keepdims=True),
                 np.sum(a.d * b.v[:, None, :] + a.v[:, None, :] * b.d, axis=-1, keepdims=True))


def _cross(a: _Dual, b: _Dual) -> _Dual:
    return _Dual(np.cross(a.v, b.v),
                 np.cross(a.d, b.v[:, None, :]) + np.cross(a.v[:, None, :], b.d))


def _sqrt(a: _Dual) -> _Dual:
    r = np.sqrt(a.v)
    return _Dual(r, a.d * (0.5 / r)[:, None, :])


def _gradient(x0, x1, x2, x3, dot, cross, sqrt):
    """Liu & Paulino (2017) Eq. (A.4)-(A.5) with j = x0, k = x1, i = x2, l = x3."""
    r_ij = x2 - x0
    r_kj = x1 - x0
    r_kl = x1 - x3
    m = cross(r_ij, r_kj)
    n = cross(r_kj, r_kl)
    kj2 = dot(r_kj, r_kj)
    kj = sqrt(kj2)
    gi = m * (kj / dot(m, m))
    gl = n * (kj / dot(n, n))
    a = dot(r_ij, r_kj) / kj2
    b = dot(r_kl, r_kj) / kj2
    return gi, gl, a, b


def fold_angle_derivatives(x0, x1, x2, x3, hessian: bool = True):
    """Fold angle, gradient and Hessian with respect to (x0, x1, x2, x3).

    Parameters
    ----------
    x0, x1, x2, x3 : (h, 3) float ndarray
        As in :func:`fold_angle`.
    hessian : bool
        Compute the (h, 12, 12) Hessian (else None).

    Returns
    -------
    phi : (h,) float ndarray, radians
    grad : (h, 12) float ndarray, 1/mm
        Ordered x0, x1, x2, x3 (3 components each).
    hess : (h, 12, 12) float ndarray or None, 1/mm^2
    """
    phi = fold_angle(x0, x1, x2, x3)
    h = len(phi)
    if not hessian:
        gi, gl, a, b = _gradient(x0, x1, x2, x3, _np_dot, np.cross, np.sqrt)
        g = _assemble(gi, gl, a, b, lambda u, c: u * c, lambda u, v: u + v, lambda u, v: u - v)
        return phi, np.concatenate(g, axis=1).reshape(h, 12), None
    eye = np.eye(12)
    X = [_Dual(x, np.broadcast_to(eye[:, 3 * q:3 * q + 3], (h, 12, 3)).copy())
         for q, x in enumerate((x0, x1, x2, x3))]
    gi, gl, a, b = _gradient(*X, _dot, _cross, _sqrt)
    g = _assemble(gi, gl, a, b, lambda u, c: u * c, lambda u, v: u + v, lambda u, v: u - v)
    grad = np.concatenate([q.v for q in g], axis=1)
    hess = np.concatenate([q.d for q in g], axis=2)  # (h, 12 seeds, 12 components)
    hess = 0.5 * (hess + hess.transpose(0, 2, 1))
    return phi, grad, hess


def _np_dot(a, b):
    return np.sum(a * b, axis=-1, keepdims=True)


def _assemble(gi, gl, a, b, mul, add, sub):
    """Gradients of phi at x0, x1, x2, x3 from the opposite-vertex gradients.

    Liu & Paulino's theta (pi when flat) has dtheta/dx_i = gi and dtheta/dx_l = -gl; our
    phi = SIGMA (theta - pi) (the sign is checked by finite differences).  Their Eq. (A.5)
    for the edge nodes is linear in the opposite-vertex gradients, so it holds for phi.
    """
    g2 = mul(gi, _const_like(a, SIGMA))
    g3 = mul(gl, _const_like(a, -SIGMA))
    one = _const_like(a, 1.0)
    g0 = sub(mul(g2, sub(a, one)), mul(g3, b))
    g1 = sub(mul(g3, sub(b, one)), mul(g2, a))
    return [g0, g1, g2, g3]


def _const_like(a, c):
    if isinstance(a, _Dual):
        return _Dual(np.full_like(a.v, c), np.zeros_like(a.d))
    return np.full_like(a, c)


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
