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
B (1 - nu) tau^2.  W is invariant under rigid motions (II is).  The energy depends on the 27
coordinates only through z = (X_u, X_v, X_uu, X_vv, X_uv); the gradient and the exact Hessian
are written in closed form in z (dn = (I - n n^T) dm / |m|, sim._kernels.plate_kernel, numba,
one stencil per iteration) and mapped back by the stencil's coefficients; both are checked by
finite differences in tests.  (Until 2026-12-12 the Hessian was forward-mode differentiation
of the gradient in 27 directions with numpy: the same numbers to 6e-16, 17x slower.)

This replaces the quadratic isometric model of sim.bending on grid meshes: that model sees
only (tr II)^2 and leaves twisting and saddle modes of a flat plate without bending
stiffness (measured: negative eigenvalues of a flat strip's Hessian under 0.5 x the Euler
load, and a 41% too soft end-moment curvature).
"""

from __future__ import annotations

import numpy as np

from accordion._numba import call_sized

from ._kernels import plate_kernel

#: fewest stencils for a parallel kernel call, by derivative order (where one thread needs
#: ~2 ms: 0.08 / 1.7 us per stencil at order 0 / 2, measured 2026-12-13;
#: accordion._numba.call_sized)
PARALLEL_MIN = {0: 25000, 1: 5000, 2: 1200}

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
    e, g, H = call_sized(plate_kernel, len(nodes), PARALLEL_MIN[int(order)],
                         np.ascontiguousarray(x, float), np.ascontiguousarray(nodes, np.int64),
                         np.ascontiguousarray(coef, float), np.ascontiguousarray(area, float),
                         float(B), float(nu), int(order))
    return e, (g if order >= 1 else None), (H if order >= 2 else None)
