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

Crease bands (sim.assembly.build_model(crease_band=True)): the stencils also sit on the
crease lines and store W(II - II0), II0 the band's rest curvature (:func:`band_rest_curvature`),
and a half model's mirror-plane vertices get stencils whose north nodes are the mirror
images of the south ones (:func:`mirror_stencils`).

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

__all__ = ["plate_stencils", "plate_energy", "boundary_vertices", "band_fraction", "band_rest_curvature",
           "mirror_stencils", "transverse_fold_signs"]

# stencil order
C, E_, W_, N_, S_, NE, NW, SE, SW = range(9)


def boundary_vertices(mesh, free_only: bool = False) -> np.ndarray:
    """(n,) bool: the vertex is an end of a boundary edge (free edge, hole rim, mirror plane;
    ``free_only``: not counting the mirror plane's edges, the mesh's ``ghosts``)."""
    from .mesh import _hinges

    boundary = _hinges(mesh.faces, mesh.n_vertices)[1][:, :2]
    if free_only and len(mesh.ghosts):
        on = np.zeros(mesh.n_vertices, bool)
        on[mesh.ghosts[:, :2].ravel()] = True
        boundary = boundary[~on[boundary].all(axis=1)]
    out = np.zeros(mesh.n_vertices, bool)
    out[boundary.ravel()] = True
    return out


def plate_stencils(mesh, across_creases: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stencils of the grid vertices inside faces.

    ``across_creases``: also at the vertices on the crease lines (every vertex that is not on
    the boundary), the crease-band model, where a crease is a band of the plate with a rest
    curvature (:func:`band_rest_curvature`) instead of a hinge line.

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
    keep = (~boundary_vertices(mesh) & mesh.in_faces)[c] if across_creases else mesh.inside[c]
    if mesh.used is not None:  # stencils reaching into a hole are dropped
        nb = np.column_stack([c + 1, c - 1, c + nx, c - nx, c + nx + 1, c + nx - 1, c - nx + 1, c - nx - 1])
        keep &= mesh.used[nb].all(axis=1)
    ii, jj, c = ii[keep], jj[keep], c[keep]
    nodes = np.column_stack([c, c + 1, c - 1, c + nx, c - nx, c + nx + 1, c + nx - 1, c - nx + 1, c - nx - 1])
    hE, hW = xs[ii + 1] - xs[ii], xs[ii] - xs[ii - 1]
    hN, hS = ys[jj + 1] - ys[jj], ys[jj] - ys[jj - 1]
    return nodes, _coefficients(hE, hW, hN, hS), 0.25 * (hE + hW) * (hN + hS)


def _coefficients(hE, hW, hN, hS) -> np.ndarray:
    """(k, 5, 9): X_u, X_v, X_uu, X_vv, X_uv of a stencil from its nodes, for the spacings."""
    k = len(hE)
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
    return coef


def band_fraction(a: np.ndarray, b: np.ndarray, centre: float | np.ndarray, S0: float) -> np.ndarray:
    """Share of each interval [a, b] (mm) that lies in the band [centre - S0, centre + S0]."""
    lo = np.maximum(a, centre - S0)
    hi = np.minimum(b, centre + S0)
    return np.clip(hi - lo, 0.0, None) / (b - a)


def transverse_fold_signs(pattern) -> np.ndarray:
    """(N, 2) float ndarray: +1 valley, -1 mountain, of transverse crease i (row i - 1) on the
    left (x < 0) and right sides: the sign of its rest fold angle (valley positive)."""
    return np.array([[1.0 if pattern.transverse_assignment(j, side) == "V" else -1.0 for side in ("left", "right")]
                     for j in range(1, pattern.N + 1)])


def band_rest_curvature(mesh, pattern, nodes: np.ndarray, S0: float, fold: float,
                        mirrored: np.ndarray | None = None):
    """Rest second fundamental form of every stencil in the crease-band model, at full fold.

    A crease of width 2 S0 folded by ``fold`` (= pi - Psi0, radians) bent uniformly has the
    rest curvature fold / (2 S0) across it (the paper's FEM: a band that its thermal gradient
    curves): II0_uu = +-fold / (2 S0) in the central crease's band |x| < S0, II0_vv in the
    transverse creases' |y - i w| < S0, signed as the hinge's rest angle (valley positive,
    ``sim.assembly``; a valley bends towards the normal X_u x X_v, II > 0).  Each stencil
    takes the band's share of its dual cell [x - h_W / 2, x + h_E / 2] (and likewise in y),
    so that the fold summed across the band, sum II0 h, is exactly ``fold`` on any grid.

    Parameters
    ----------
    mesh : Mesh (grid)
    pattern : accordion.pattern.Pattern
    nodes : (k, 9) int ndarray, from :func:`plate_stencils` (and :func:`mirror_stencils`)
    S0 : float, mm
    fold : float, radians
    mirrored : (k, 9) bool ndarray, optional
        The mirror stencils' image nodes (their north half-cell is the mirror of the south).

    Returns
    -------
    rest_central, rest_transverse : (k, 3) float ndarray, 1/mm
        (II_uu, II_vv, II_uv) of the two crease families, to be scaled by their folding
        progress.
    kind : (k,) int ndarray
        0 face, 1 central band, 2 transverse band (the larger share; energies by kind).
    """
    X = mesh.vertices
    xc, yc = X[nodes[:, C], 0], X[nodes[:, C], 1]
    xa = 0.5 * (X[nodes[:, W_], 0] + xc)
    xb = 0.5 * (X[nodes[:, E_], 0] + xc)
    ya = 0.5 * (X[nodes[:, S_], 1] + yc)
    yb = 0.5 * (X[nodes[:, N_], 1] + yc)
    if mirrored is not None:
        yb = np.where(mirrored[:, N_], 2 * yc - ya, yb)
    kappa = fold / (2.0 * S0)
    k = len(nodes)
    rc, rt = np.zeros((k, 3)), np.zeros((k, 3))
    fc = band_fraction(xa, xb, 0.0, S0)
    rc[:, 0] = -kappa * fc  # the central crease is a mountain
    i = np.clip(np.rint(yc / pattern.w), 1, pattern.N).astype(int)
    ft = band_fraction(ya, yb, i * pattern.w, S0)
    left = np.clip(-xa, 0.0, None).clip(max=xb - xa) / (xb - xa)
    sign = transverse_fold_signs(pattern)
    rt[:, 1] = kappa * ft * (left * sign[i - 1, 0] + (1.0 - left) * sign[i - 1, 1])
    kind = np.where((fc > 0) | (ft > 0), np.where(fc >= ft, 1, 2), 0)
    return rc, rt, kind


def mirror_stencils(mesh) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Stencils of a half model's vertices on its mirror plane y = m (the crease-band model,
    whose middle transverse crease is a band across the mirror plane): the north nodes are
    the mirror images of the south ones, (x, 2 m - y, z), and each stencil carries half of its
    dual cell's area (the half model holds half of the mirror line's energy, as its mirror
    hinges hold half of theirs).  Free-edge vertices and those next to a hole get none.

    Returns
    -------
    nodes, coef, area : as :func:`plate_stencils` (N, NE, NW name the S, SE, SW nodes)
    mirrored : (k, 9) bool ndarray, the nodes that enter as their mirror image
    """
    if mesh.mirror_y is None:
        raise ValueError("mirror stencils need a half model")
    xs = mesh.xs
    nx, ny = len(xs), len(mesh.ys)
    ii = np.arange(1, nx - 1)
    c = (ny - 1) * nx + ii
    nodes = np.column_stack([c, c + 1, c - 1, c - nx, c - nx, c - nx + 1, c - nx - 1, c - nx + 1, c - nx - 1])
    keep = mesh.in_faces[nodes].all(axis=1) & ~boundary_vertices(mesh, free_only=True)[c]  # as plate_stencils
    ii, nodes = ii[keep], nodes[keep]
    hE, hW = xs[ii + 1] - xs[ii], xs[ii] - xs[ii - 1]
    hS = np.full(len(ii), mesh.ys[-1] - mesh.ys[-2])
    coef = _coefficients(hE, hW, hS, hS)
    mirrored = np.zeros(nodes.shape, bool)
    mirrored[:, [N_, NE, NW]] = True
    return nodes, coef, 0.5 * 0.25 * (hE + hW) * (2 * hS), mirrored


def plate_energy(x: np.ndarray, nodes: np.ndarray, coef: np.ndarray, area: np.ndarray, B: float,
                 nu: float, order: int = 2, rest: np.ndarray | None = None, mirrored: np.ndarray | None = None,
                 mirror_y: float = 0.0):
    """Plate bending energy per stencil and its derivatives.

    Parameters
    ----------
    x : (n, 3) float ndarray, mm
    nodes, coef, area : from :func:`plate_stencils`
    B : float, N mm
    nu : float
    order : {0, 1, 2}
    rest : (k, 3) float ndarray, 1/mm, optional
        Rest (II_uu, II_vv, II_uv) of each stencil (zero: a flat sheet).
    mirrored : (k, 9) bool ndarray, optional
        Nodes that enter as their mirror image about y = ``mirror_y`` (:func:`mirror_stencils`).

    Returns
    -------
    energy : (k,) float ndarray, N mm
    grad : (k, 27) float ndarray, N, or None
    hess : (k, 27, 27) float ndarray, N/mm, or None
    """
    k = len(nodes)
    ysign = np.ones((k, 9)) if mirrored is None else np.where(mirrored, -1.0, 1.0)
    yoff = np.zeros((k, 9)) if mirrored is None else np.where(mirrored, 2.0 * mirror_y, 0.0)
    e, g, H = call_sized(plate_kernel, k, PARALLEL_MIN[int(order)],
                         np.ascontiguousarray(x, float), np.ascontiguousarray(nodes, np.int64),
                         np.ascontiguousarray(coef, float), np.ascontiguousarray(area, float),
                         np.zeros((k, 3)) if rest is None else np.ascontiguousarray(rest, float), ysign, yoff,
                         float(B), float(nu), int(order))
    return e, (g if order >= 1 else None), (H if order >= 2 else None)
