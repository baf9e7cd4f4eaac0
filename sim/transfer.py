"""Carry an equilibrium from one mesh of a pattern onto another (mesh sequencing).

A converged state on a coarser mesh, interpolated onto a finer one, is a start close to the
finer mesh's equilibrium, so Newton there needs a few tens of iterations instead of the
hundreds of the whole folding protocol (nested iteration: solve on a coarse grid, prolong,
correct; Bank and Rose 1982, doi:10.1137/0719057, and the "full multigrid" start of Brandt
1977, doi:10.1090/S0025-5718-1977-0431719-X).  Measured on N=3 l=12 w=10 t=0.1 with holes
(half model, h_max = w/3): the protocol at h_min = r/6 took 246 iterations and 26.7 s; the
same mesh started from the r/3 equilibrium took 27 iterations and 3.2 s and reached the same
state (R = 68.4431 mm both, energies equal to the 7 digits printed).

The interpolation is piecewise linear over each face separately (a Delaunay triangulation of
the source mesh's nodes in that face), so the fold stays on the crease lines, which are mesh
lines of both meshes; target nodes outside the source's triangulation (the rims of holes cut
from coarser triangles) are extrapolated linearly from a triangle at their nearest source
node.  The result is then moved rigidly onto the target model's supports
(:func:`sim.boundary.rigid_constraints`): they fix the frame at nodes that the two meshes need
not share (a hole's edge node on the mirror plane, the central-crease node nearest the
middle).

Interpolated so, a faceted state compresses the target triangles that straddle the source's
kinked mesh lines (a triangle's nodes land on two facets and it becomes their chord): on the
paper's N=13 l=60 w=14.3 pattern, medium without holes carried onto the holes mesh, the start
held 13x the equilibrium's energy, mostly membrane.  :func:`relax_membrane` then takes the
in-plane strain out by as-rigid-as-possible iterations (each triangle's nearest rotation, then
one linear least-squares solve for the positions), which leave the bending to Newton.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.optimize import least_squares
from scipy.sparse.linalg import splu
from scipy.spatial import Delaunay, cKDTree
from scipy.spatial.transform import Rotation

from accordion.pattern import Pattern

from .membrane import rest_shape
from .mesh import Mesh

__all__ = ["transfer_state", "relax_membrane"]

_TOL = 1e-9  # mm: a node on a face's border belongs to both faces
#: as-rigid-as-possible iterations after the interpolation (transfer_state(relax=))
RELAX_ITERATIONS = 20


def _mirror_complete(x: np.ndarray, mesh: Mesh) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rest positions, states and used flags of a half mesh completed by its mirror image."""
    ym = mesh.mirror_y
    X = mesh.vertices
    up = X[:, 1] < ym - _TOL  # the mirror plane's own nodes are not repeated
    Xm, xm = X[up].copy(), x[up].copy()
    Xm[:, 1] = 2.0 * ym - Xm[:, 1]
    xm[:, 1] = 2.0 * ym - xm[:, 1]
    return np.vstack([X, Xm]), np.vstack([x, xm]), np.concatenate([mesh.in_faces, mesh.in_faces[up]])


def _to_supports(x: np.ndarray, X: np.ndarray, fixed: np.ndarray, used: np.ndarray) -> np.ndarray:
    """``x`` moved by the rigid motion that best puts the fixed DOFs of the ``used`` nodes at
    their rest values, then every fixed DOF set exactly (the supports only fix the frame)."""
    fixed_all = np.asarray(fixed, int)
    fixed = fixed_all[used[fixed_all // 3]]  # not the idle grid nodes inside holes
    nodes = np.unique(fixed // 3)
    centre = x[nodes].mean(axis=0)
    row, comp = np.searchsorted(nodes, fixed // 3), fixed % 3  # each fixed DOF in (nodes, xyz)

    def moved(p, pts):
        return Rotation.from_rotvec(p[:3]).apply(pts - centre) + centre + p[3:]

    def resid(p):
        return (moved(p, x[nodes]) - X[nodes])[row, comp]

    p = least_squares(resid, np.zeros(6), method="lm" if len(fixed) >= 6 else "trf").x
    out = np.ascontiguousarray(moved(p, x))  # ravel() below must be a view
    out.ravel()[fixed_all] = X.ravel()[fixed_all]
    return out


def transfer_state(x: np.ndarray, source: Mesh, target: Mesh, pattern: Pattern,
                   fixed: np.ndarray | None = None, relax: int = RELAX_ITERATIONS) -> np.ndarray:
    """Positions for the nodes of ``target`` interpolated from a state of ``source``.

    Parameters
    ----------
    x : (n_source, 3) float ndarray, mm
        A state of the source mesh (an equilibrium, in the frame of its supports).
    source, target : Mesh
        Two meshes of ``pattern`` (:func:`sim.mesh.accordion_mesh`), with or without holes.
        A half source may go onto a full target (completed by its mirror image); a full
        source onto a half target only keeps the half y <= mirror_y, which is right only
        for a symmetric state.
    pattern : Pattern
    fixed : (f,) int ndarray, optional
        The target model's fixed DOFs (3 node + component, :func:`sim.boundary.rigid_constraints`):
        the state is moved rigidly onto them and they are set to their rest values.  Grid
        nodes inside holes keep their rest positions.
    relax : int
        Iterations of :func:`relax_membrane` on the interpolated state (0: none).

    Returns
    -------
    (n_target, 3) float ndarray, mm
    """
    x = np.asarray(x, float).reshape(-1, 3)
    if len(x) != source.n_vertices:
        raise ValueError(f"the state has {len(x)} nodes, the source mesh {source.n_vertices}")
    Xs, used = source.vertices, source.in_faces
    if source.mirror_y is not None and target.mirror_y is None:
        Xs, x, used = _mirror_complete(x, source)
    Xt, used_t = target.vertices, target.in_faces
    out = Xt.copy()
    l, w = pattern.l, pattern.w
    n_rows = int(round(np.max(Xt[:, 1]) / w))
    for xa, xb in ((-l, 0.0), (0.0, l)):
        for j in range(n_rows):
            ya, yb = j * w, (j + 1) * w
            face_t = np.flatnonzero(used_t & _in_box(Xt, xa, xb, ya, yb))
            if len(face_t) == 0:
                continue
            face_s = np.flatnonzero(used & _in_box(Xs, xa, xb, ya, yb))
            if len(face_s) < 3:
                raise ValueError(f"the source mesh has no face at x in [{xa:g}, {xb:g}], y in [{ya:g}, {yb:g}] mm")
            out[face_t] = _interpolate(Xs[face_s, :2], x[face_s], Xt[face_t, :2])
    if fixed is not None and len(fixed):
        out = _to_supports(out, Xt, fixed, used_t)
    if relax:
        out = relax_membrane(out, target, fixed, relax)[0]
    return out


def _interpolate(P: np.ndarray, values: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """Piecewise-linear interpolation of ``values`` (k, 3) at the nodes P (k, 2) to the points
    Q (q, 2) over a Delaunay triangulation of P; points outside it are extrapolated linearly
    from a triangle at their nearest node (taking that node's value instead would collapse the
    finer mesh's edges on a hole's rim onto it: a large strain at the start)."""
    tri = Delaunay(P)
    s = tri.find_simplex(Q)
    out_s = s < 0
    if out_s.any():
        _, near = cKDTree(P).query(Q[out_s])
        s[out_s] = tri.vertex_to_simplex[near]
    T = tri.transform[s]  # (q, 3, 2): barycentric map of each point's triangle
    b = np.einsum("qij,qj->qi", T[:, :2], Q - T[:, 2])
    bary = np.column_stack([b, 1.0 - b.sum(axis=1)])
    return np.einsum("qi,qij->qj", bary, values[tri.simplices[s]])


def relax_membrane(x: np.ndarray, mesh: Mesh, fixed: np.ndarray | None = None,
                   iterations: int = RELAX_ITERATIONS) -> tuple[np.ndarray, np.ndarray]:
    """Take in-plane strain out of a state by as-rigid-as-possible (ARAP) iterations.

    Minimises sum_t A_t ||F_t - Q_t||_F^2 over the node positions, F_t the (3, 2) deformation
    gradient of triangle t from its flat rest shape and Q_t its nearest (3, 2) matrix with
    orthonormal columns, by the local/global iteration of Sorkine and Alexa, "As-rigid-as-
    possible surface modeling" (SGP 2007), in the per-triangle form of Liu et al., "A
    local/global approach to mesh parameterization" (SGP 2008): local, Q_t = U V^T from the SVD
    of F_t; global, one solve of the (cotangent-weighted) Laplacian system per coordinate,
    whose matrix is factorised once.  The energy never increases.  Bending is not in it: the
    dihedral angles move only as far as the strain relief needs, and Newton finishes from
    there.  An isometric state (every F_t orthonormal, e.g. a fold along mesh lines) is a
    fixed point.

    Parameters
    ----------
    x : (n, 3) float ndarray, mm
        A state of ``mesh``.
    mesh : Mesh
    fixed : (f,) int ndarray, optional
        Fixed DOFs (3 node + component), kept as they are; None: one node is held (the
        translation), the rotation follows the triangles'.
    iterations : int

    Returns
    -------
    x : (n, 3) float ndarray, mm
        Grid nodes inside holes (in no triangle) are returned unchanged.
    energy : (iterations + 1,) float ndarray, mm^2
        The ARAP energy before each iteration and after the last.
    """
    x = np.array(x, float).reshape(-1, 3)
    F = mesh.faces
    n, m = mesh.n_vertices, len(F)
    grad, area = rest_shape(mesh.vertices, F)  # F_t[c, a] = sum_k x[F[t, k], c] grad[t, k, a]
    rows = np.broadcast_to(2 * np.arange(m)[:, None, None] + np.arange(2), (m, 3, 2))
    cols = np.broadcast_to(F[:, :, None], (m, 3, 2))
    G = sp.csr_matrix((grad.ravel(), (rows.ravel(), cols.ravel())), shape=(2 * m, n))
    wts = np.repeat(area, 2)
    L = (G.T @ sp.diags(wts) @ G).tocsc()
    used = mesh.in_faces
    if fixed is None or not len(fixed):
        fixed = 3 * int(np.flatnonzero(used)[0]) + np.arange(3)
    fixed = np.asarray(fixed, int)
    systems = []
    for c in range(3):
        held = fixed[fixed % 3 == c] // 3
        free = np.setdiff1d(np.flatnonzero(used), held)
        systems.append((free, held, splu(L[free][:, free].tocsc())))

    def rotations(x):
        Ft = np.einsum("tkc,tka->tca", x[F], grad)
        U, _, Vt = np.linalg.svd(Ft, full_matrices=False)  # the nearest Q: the polar factor U V^T
        Q = U @ Vt
        return float(np.sum(area * np.sum((Ft - Q) ** 2, axis=(1, 2)))), Q

    history = []
    for _ in range(iterations):
        e, Q = rotations(x)
        history.append(e)
        for c, (free, held, lu) in enumerate(systems):
            rhs = G.T @ (wts * Q[:, c, :].ravel()) - L[:, held] @ x[held, c]
            x[free, c] = lu.solve(rhs[free])
    history.append(rotations(x)[0])
    return x, np.asarray(history)


def _in_box(X: np.ndarray, xa: float, xb: float, ya: float, yb: float) -> np.ndarray:
    return ((X[:, 0] >= xa - _TOL) & (X[:, 0] <= xb + _TOL) & (X[:, 1] >= ya - _TOL) & (X[:, 1] <= yb + _TOL))
