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

__all__ = ["plate_stencils", "fitted_stencils", "plate_energy"]

#: nodes of a fitted stencil (sim.plate.fitted_stencils)
FIT_NODES = 10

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


def fitted_stencils(mesh, n_nodes: int = FIT_NODES):
    """Stencils of least-squares quadratic fits, for unstructured meshes (sim.unstructured).

    Every node gets one stencil per face of the pattern it belongs to (a node on a crease
    line two, a vertex up to four), made of the ``n_nodes`` nodes of that face nearest to it
    in the rest configuration, itself included: the rows X_u, ..., X_uv are the weighted
    least-squares fit of X(u, v) ~ a + b u + c v + (d u^2 + e v^2)/2 + f u v over them
    (weights (1 - (d_j / 1.5 d_max)^2)^2, d_j the rest distance), exact on quadratics, so a
    cylinder stores (B/2) c^2 per area at any angle to the mesh as on the grid.  The stencil's
    area is the node's barycentric area in that face (a third of its triangles' areas), so the
    stencils tile the sheet exactly, boundary strips included, and no boundary hinges are
    needed (the grid leaves out crease and boundary nodes, sim.assembly._boundary_face_hinges).

    Returns
    -------
    nodes : (k, n_nodes) int ndarray
    coef : (k, 5, n_nodes) float ndarray, 1/mm or 1/mm^2
    area : (k,) float ndarray, mm^2
    """
    from scipy.spatial import cKDTree

    X = mesh.vertices[:, :2]
    F = mesh.faces
    region = mesh.face_region
    nodes_out, coef_out, area_out = [], [], []
    tri_area = 0.5 * np.abs(np.cross(X[F[:, 1]] - X[F[:, 0]], X[F[:, 2]] - X[F[:, 0]]))
    for f in np.unique(region):
        tris = F[region == f]
        members = np.unique(tris)
        bary = np.bincount(tris.ravel(), weights=np.repeat(tri_area[region == f] / 3.0, 3),
                           minlength=len(X))[members]
        k = min(n_nodes, len(members))
        if k < 6:
            raise ValueError(f"a face of the mesh has {len(members)} nodes: too few for a quadratic fit")
        d, idx = cKDTree(X[members]).query(X[members], k=k)
        nb = members[idx]  # (c, k), the centre first
        du = X[nb] - X[members][:, None, :]
        wgt = (1.0 - (d / (1.5 * d[:, -1:])) ** 2) ** 2
        P = np.stack([np.ones_like(d), du[..., 0], du[..., 1], 0.5 * du[..., 0] ** 2,
                      0.5 * du[..., 1] ** 2, du[..., 0] * du[..., 1]], axis=2)  # (c, k, 6)
        PW = P * wgt[..., None]
        M = np.einsum("cki,ckj->cij", PW, P)
        cond = np.linalg.cond(M)
        if np.any(cond > 1e12):
            raise ValueError("a fitted plate stencil is degenerate (nodes nearly collinear)")
        C = np.linalg.solve(M, np.transpose(PW, (0, 2, 1)))  # (c, 6, k)
        if k < n_nodes:  # pad with the centre at zero weight
            nb = np.concatenate([nb, np.repeat(nb[:, :1], n_nodes - k, axis=1)], axis=1)
            C = np.concatenate([C, np.zeros((len(C), 6, n_nodes - k))], axis=2)
        nodes_out.append(nb)
        coef_out.append(C[:, 1:])
        area_out.append(bary)
    return np.concatenate(nodes_out), np.concatenate(coef_out), np.concatenate(area_out)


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
