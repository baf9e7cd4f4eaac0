"""Which APSS curvatures to trust: vertices whose support is cut by an open boundary.

APSS fits a sphere to the neighbours inside the support h; near an open boundary or a
hole the neighbourhood is one-sided and the fit is biased by tens of percent
(``shared/research/scan-apss.md``).  Measured on 40k-vertex cylinder and saddle patches at
filter scales 5 and 10 (``benchmarks/results/stability.md``): the 90th percentile of the H
error is below 0.2% once the vertex is at least h from the boundary, 2-20% between h/2
and h, and 40-170% within h/4.

* Meshes: a vertex is trusted when its Euclidean distance to the nearest boundary vertex
  (edge used by one face) is at least its support h; boundary loops smaller than
  ``TRUST_MIN_HOLE`` h (the one-ring holes left by removed outliers) are ignored unless
  they are at least half as large as the largest loop (a surface's own edges: an open
  cylinder's two rims at a support of several times its size were both ignored, every
  vertex trusted and H 30% off, outside check 2026-12-13).
* Any surface: a vertex whose support exceeds ``MAX_SUPPORT_EXTENT`` x the surface's
  bounding-box diagonal is not trusted (the fit then spans the whole object).
* Point clouds (no boundary edges): when the weighted centroid of the neighbours is
  within ``TRUST_OFFSET`` h of the projected point in the tangent plane.
"""

from __future__ import annotations

import numpy as np

__all__ = ["boundary_vertices", "boundary_loops", "boundary_mask", "boundary_distance", "cloud_edge",
           "max_trusted_support", "trusted_mask", "TRUST_OFFSET", "EDGE_OFFSET"]

#: Largest tangential centroid offset (in units of the support) of a trusted vertex of a
#: point cloud: interior vertices of the test patches stay below 0.02, vertices within h
#: of a boundary exceed it.
TRUST_OFFSET = 0.02
#: Holes smaller than this fraction of the support (e.g. a removed outlier's one ring)
#: do not make their surroundings untrusted.
TRUST_MIN_HOLE = 0.25
#: A point of a point cloud is on an edge when the centroid of its ``EDGE_NEIGHBOURS``
#: nearest neighbours lies more than this many mean neighbour distances from it in its
#: tangent plane.  Measured on idealised accordion clouds (spacing 0.3-0.6 mm, noise 0-0.1
#: mm): points three spacings or more from any edge 0.09-0.33 at most (0.33: noise a third
#: of the spacing), points of the sheet's outer edge 0.42-0.46 and above (5th percentile).
EDGE_OFFSET = 0.35
EDGE_NEIGHBOURS = 32
#: Largest trusted support, in units of the surface's bounding-box diagonal.
MAX_SUPPORT_EXTENT = 0.5


def boundary_vertices(faces: np.ndarray, n: int) -> np.ndarray:
    """Vertices on an edge used by exactly one face.

    Parameters
    ----------
    faces : (m, 3) int ndarray
    n : int
        Number of vertices.

    Returns
    -------
    (n,) bool ndarray
    """
    i, j = _boundary_edges(faces, n)
    out = np.zeros(n, bool)
    out[i] = True
    out[j] = True
    return out


def _boundary_edges(faces: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The two ends (vertex indices) of every edge used by exactly one face."""
    F = np.asarray(faces, np.int64)
    E = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    key = E[:, 0] * n + E[:, 1]
    uniq, cnt = np.unique(key, return_counts=True)
    b = uniq[cnt == 1]
    return b // n, b % n


def boundary_loops(points: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The surface's boundary loops (edges used by exactly one face), each with its extent.

    Parameters
    ----------
    points : (n, 3) float ndarray
    faces : (m, 3) int ndarray

    Returns
    -------
    vertices : (k,) int ndarray
        The boundary vertices.
    loop : (k,) int ndarray
        Each one's loop (connected component of the boundary edges), 0 .. n_loops - 1.
    extent : (n_loops,) float ndarray
        Each loop's largest bounding-box side, in the points' unit.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    P = np.asarray(points, float)
    n = len(P)
    i, j = _boundary_edges(faces, n)
    if not len(i):
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0)
    _, lab = connected_components(coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n)), directed=False)
    bv = np.unique(np.concatenate([i, j]))
    _, loop = np.unique(lab[bv], return_inverse=True)
    lo = np.full((loop.max() + 1, 3), np.inf)
    hi = np.full((loop.max() + 1, 3), -np.inf)
    np.minimum.at(lo, loop, P[bv])
    np.maximum.at(hi, loop, P[bv])
    return bv, loop, (hi - lo).max(axis=1)


def boundary_mask(points: np.ndarray, faces: np.ndarray, min_hole: float = 0.0) -> np.ndarray:
    """Vertices on the surface's boundary loops, small loops left out.

    Parameters
    ----------
    points : (n, 3) float ndarray
    faces : (m, 3) int ndarray
    min_hole : float
        Boundary loops whose extent (largest bounding-box side, mm) is below this are
        left out, unless at least half as large as the largest loop: a removed outlier
        leaves a one-ring hole that hardly changes the fit.

    Returns
    -------
    (n,) bool ndarray
    """
    b = np.zeros(len(points), bool)
    bv, loop, ext = boundary_loops(points, faces)
    if len(bv):
        big = (ext >= min_hole) | (ext >= 0.5 * ext.max()) if min_hole > 0 else np.ones(len(ext), bool)
        b[bv[big[loop]]] = True
    return b


def boundary_distance(points: np.ndarray, faces: np.ndarray, min_hole: float = 0.0) -> np.ndarray:
    """Euclidean distance from each vertex to the nearest boundary vertex (inf if closed).

    Parameters
    ----------
    points : (n, 3) float ndarray
    faces : (m, 3) int ndarray
    min_hole : float
        As in :func:`boundary_mask`.

    Returns
    -------
    (n,) float ndarray
    """
    from scipy.spatial import cKDTree

    P = np.asarray(points, float)
    b = boundary_mask(P, faces, min_hole)
    if not b.any():
        return np.full(len(P), np.inf)
    d, _ = cKDTree(P[b]).query(P, workers=-1)
    return d


def cloud_edge(points: np.ndarray, tree, which: np.ndarray) -> np.ndarray:
    """Which of the points ``which`` lie on an edge of the point cloud (an open boundary
    or a hole's rim), by the tangential offset of their neighbours' centroid
    (``EDGE_OFFSET``, ``EDGE_NEIGHBOURS``; the tangent plane from the neighbours'
    covariance).

    Parameters
    ----------
    points : (n, 3) float ndarray
    tree : scipy.spatial.cKDTree
        Of ``points``.
    which : (m,) int ndarray
        Indices of the points to test.

    Returns
    -------
    (m,) bool ndarray
    """
    P = np.asarray(points, float)
    which = np.asarray(which, np.int64)
    if len(which) == 0:
        return np.zeros(0, bool)
    k = min(EDGE_NEIGHBOURS, len(P) - 1)
    if k < 3:
        return np.ones(len(which), bool)
    d, idx = tree.query(P[which], k + 1)
    Q = P[idx[:, 1:]] - P[which][:, None]
    c = Q.mean(axis=1)
    Qc = Q - c[:, None]
    normal = np.linalg.eigh(np.einsum("nki,nkj->nij", Qc, Qc))[1][:, :, 0]
    tangential = c - np.sum(c * normal, axis=1)[:, None] * normal
    return np.linalg.norm(tangential, axis=1) > EDGE_OFFSET * d[:, 1:].mean(axis=1)


def max_trusted_support(points: np.ndarray) -> float:
    """Largest support (mm) trusted on this surface: ``MAX_SUPPORT_EXTENT`` x the points'
    bounding-box diagonal."""
    P = np.asarray(points, float)
    return MAX_SUPPORT_EXTENT * float(np.linalg.norm(np.ptp(P, axis=0))) if len(P) else 0.0


def trusted_mask(points: np.ndarray, faces: np.ndarray | None, curvature) -> np.ndarray:
    """Vertices whose APSS curvature is not biased by a boundary.

    Parameters
    ----------
    points : (n, 3) float ndarray
    faces : (m, 3) int ndarray or None
    curvature : scan.apss.Curvature

    Returns
    -------
    (n,) bool ndarray
        False also where the curvature is NaN.
    """
    ok = np.isfinite(curvature.mean)
    ok &= curvature.support <= max_trusted_support(points)
    if faces is not None and len(faces):
        h = curvature.support
        return ok & (boundary_distance(points, faces, TRUST_MIN_HOLE * float(np.median(h))) >= h)
    with np.errstate(invalid="ignore"):
        return ok & (curvature.centroid_offset < TRUST_OFFSET)
