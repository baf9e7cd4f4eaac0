"""Kirchhoff plate bending on a tensor grid: the full (B/2)[(tr II)^2 - 2(1-nu) det II].

At every grid vertex inside a face, the surface's second fundamental form is taken from
finite differences on the 3 x 3 grid stencil in the rest coordinates (u, v) = (x, y):

    X_u = (X_E - X_W)/(hE + hW),  X_uu = 2[(X_E - X)/hE - (X - X_W)/hW]/(hE + hW),
    X_uv = (X_NE - X_NW - X_SE + X_SW)/((hE + hW)(hN + hS)),   (likewise in v)
    n = X_u x X_v / |X_u x X_v|,  II_ab = X_ab . n,

and the vertex stores W = (B/2) A [(II_11 + II_22)^2 - 2(1 - nu)(II_11 II_22 - II_12^2)] with
A = (hE + hW)(hN + hS)/4.  For a near-isometric deformation of the flat sheet (metric ~ I),
II is the shape operator, so W is the Kirchhoff plate energy (Koiter's bending term; e.g.
Ciarlet, An Introduction to Differential Geometry with Applications to Elasticity, 2005,
ch. 4): a cylinder of curvature c stores (B/2) c^2 per area at any angle to the grid
(second-order finite differences are exact on quadratics), a twist tau stores
B (1 - nu) tau^2.  W is invariant under rigid motions (II is).  The gradient is written in
closed form (dn = (I - n n^T) dm / |m|) and its Jacobian (the Hessian) is computed exactly by
forward-mode differentiation (sim.hinge._Dual), checked by finite differences in tests.

This replaces the quadratic isometric model of sim.bending on grid meshes: that model sees
only (tr II)^2 and leaves twisting and saddle modes of a flat plate without bending
stiffness (measured: negative eigenvalues of a flat strip's Hessian under 0.5 x the Euler
load, and a 41% too soft end-moment curvature).
"""

from __future__ import annotations

import numpy as np

from .hinge import _cross, _dot, _Dual, _sqrt

__all__ = ["plate_stencils", "plate_energy"]

# stencil order
C, E_, W_, N_, S_, NE, NW, SE, SW = range(9)


def plate_stencils(mesh) -> tuple[np.ndarray, np.ndarray]:
    """Stencils of the grid vertices inside faces.

    Returns
    -------
    nodes : (k, 9) int ndarray
        [C, E, W, N, S, NE, NW, SE, SW] node indices.
    coef : (k, 5, 9) float ndarray, 1/mm or 1/mm^2
        Rows: X_u, X_v, X_uu, X_vv, X_uv as combinations of the 9 nodes.
    area : (k,) float ndarray, mm^2
    """
    xs, ys = mesh.xs, mesh.ys
    nx = len(xs)
    ii, jj = np.meshgrid(np.arange(1, nx - 1), np.arange(1, len(ys) - 1))
    ii, jj = ii.ravel(), jj.ravel()
    c = jj * nx + ii
    keep = mesh.inside[c]
    if mesh.used is not None:  # stencils reaching into a hole are dropped
        nb = np.column_stack([c + 1, c - 1, c + nx, c - nx, c + nx + 1, c + nx - 1, c - nx + 1, c - nx - 1])
        keep &= mesh.used[nb].all(axis=1)
    ii, jj, c = ii[keep], jj[keep], c[keep]
    nodes = np.column_stack([c, c + 1, c - 1, c + nx, c - nx, c + nx + 1, c + nx - 1, c - nx + 1, c - nx - 1])
    hE, hW = xs[ii + 1] - xs[ii], xs[ii] - xs[ii - 1]
    hN, hS = ys[jj + 1] - ys[jj], ys[jj] - ys[jj - 1]
    k = len(c)
    coef = np.zeros((k, 5, 9))
    coef[:, 0, E_], coef[:, 0, W_] = 1 / (hE + hW), -1 / (hE + hW)
    coef[:, 1, N_], coef[:, 1, S_] = 1 / (hN + hS), -1 / (hN + hS)
    coef[:, 2, E_] = 2 / (hE * (hE + hW))
    coef[:, 2, W_] = 2 / (hW * (hE + hW))
    coef[:, 2, C] = -coef[:, 2, E_] - coef[:, 2, W_]
    coef[:, 3, N_] = 2 / (hN * (hN + hS))
    coef[:, 3, S_] = 2 / (hS * (hN + hS))
    coef[:, 3, C] = -coef[:, 3, N_] - coef[:, 3, S_]
    d = 1 / ((hE + hW) * (hN + hS))
    coef[:, 4, NE], coef[:, 4, SW] = d, d
    coef[:, 4, NW], coef[:, 4, SE] = -d, -d
    return nodes, coef, 0.25 * (hE + hW) * (hN + hS)


def _combine(coef_row, X):
    """sum_j coef[:, j] X_j for a list X of 9 (dual or array) vectors."""
    out = None
    for j, Xj in enumerate(X):
        cj = coef_row[:, j:j + 1]
        if not np.any(cj):
            continue
        term = Xj.scale(cj) if isinstance(Xj, _Dual) else Xj * cj
        out = term if out is None else out + term
    return out


def _gradient(X, coef, area, B, nu, dot, cross, sqrt):
    """Energy pieces and the closed-form gradient for node lists X (arrays or duals)."""
    Xu, Xv = _combine(coef[:, 0], X), _combine(coef[:, 1], X)
    Xab = [_combine(coef[:, q], X) for q in (2, 3, 4)]
    m = cross(Xu, Xv)
    mn = sqrt(dot(m, m))
    n = m / mn
    II = [dot(a, n) for a in Xab]
    tr = II[0] + II[1]
    Ba = (B * area)[:, None]
    w11 = _scale(tr - _scale(II[1], 1 - nu), Ba)
    w22 = _scale(tr - _scale(II[0], 1 - nu), Ba)
    w12 = _scale(II[2], 2 * (1 - nu) * Ba)
    grads = []
    # y = sum_q W_q (X_q - n (n . X_q)) / |m|, the adjoint of n through m
    acc = Xab[0] * w11 + Xab[1] * w22 + Xab[2] * w12
    y = (acc - n * dot(n, acc)) / mn
    for j in range(9):
        g = None
        for q, wq in ((2, w11), (3, w22), (4, w12)):
            cq = coef[:, q, j:j + 1]
            if np.any(cq):
                t = n * _scale(wq, cq)
                g = t if g is None else g + t
        cu, cv = coef[:, 0, j:j + 1], coef[:, 1, j:j + 1]
        if np.any(cu):
            t = _scale(cross(Xv, y), cu)
            g = t if g is None else g + t
        if np.any(cv):
            t = _scale(cross(y, Xu), cv)
            g = t if g is None else g + t
        grads.append(g)
    return II, grads


def _scale(a, c):
    return a.scale(c) if isinstance(a, _Dual) else a * c


def _np_dot(a, b):
    return np.sum(a * b, axis=-1, keepdims=True)


def plate_energy(x: np.ndarray, nodes: np.ndarray, coef: np.ndarray, area: np.ndarray, B: float,
                 nu: float, order: int = 2):
    """Plate bending energy per stencil and its derivatives.

    Parameters
    ----------
    x : (n, 3) float ndarray, mm
    nodes, coef, area : from :func:`plate_stencils`
    B : float, N mm
    nu : float
    order : {0, 1, 2}

    Returns
    -------
    energy : (k,) float ndarray, N mm
    grad : (k, 27) float ndarray, N, or None
    hess : (k, 27, 27) float ndarray, N/mm, or None
    """
    X = [x[nodes[:, j]] for j in range(9)]
    if order < 2:
        II, grads = _gradient(X, coef, area, B, nu, _np_dot, np.cross, np.sqrt)
        a, b, c = (q[:, 0] for q in II)
        e = 0.5 * B * area * ((a + b) ** 2 - 2 * (1 - nu) * (a * b - c**2))
        if order == 0:
            return e, None, None
        return e, np.concatenate(grads, axis=1), None
    k = len(nodes)
    eye = np.eye(27)
    Xd = [_Dual(X[j], np.broadcast_to(eye[:, 3 * j:3 * j + 3], (k, 27, 3)).copy()) for j in range(9)]
    II, grads = _gradient(Xd, coef, area, B, nu, _dot, _cross, _sqrt)
    a, b, c = (q.v[:, 0] for q in II)
    e = 0.5 * B * area * ((a + b) ** 2 - 2 * (1 - nu) * (a * b - c**2))
    grad = np.concatenate([g.v for g in grads], axis=1)
    hess = np.concatenate([g.d for g in grads], axis=2)
    return e, grad, 0.5 * (hess + hess.transpose(0, 2, 1))
