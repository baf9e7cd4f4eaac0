"""Reading scans (PLY ascii/binary, OBJ, STL, point-cloud PLY) and cleaning them.

Every cleaning step keeps the bookkeeping from the input vertices to the cleaned ones,
so that results can be written back *in input vertex order*: a removed vertex gets NaN,
a merged duplicate gets the value of the vertex it was merged into.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = [
    "ScanFormatError",
    "RawScan",
    "CleanScan",
    "load_scan",
    "clean_scan",
    "vertex_normals",
    "wound_inward",
    "estimate_normals",
    "to_input_order",
    "winding_inconsistency",
]

#: File suffixes read by :func:`load_scan`.
SUFFIXES = (".ply", ".obj", ".stl")
#: Neighbours of the statistical outlier tests.
OUTLIER_K = 24
#: Robust z-score (median + z * 1.4826 MAD) above which a vertex is an outlier.
OUTLIER_Z = 8.0
#: An outlier is at least this many point spacings off its neighbours' plane ...
OUTLIER_MIN_RESIDUAL = 1.5
#: ... or its neighbours are this many times further than usual.
OUTLIER_MIN_DISTANCE_RATIO = 3.0
#: Connected pieces smaller than this fraction of the largest are removed.
MIN_COMPONENT_FRACTION = 0.02


class ScanFormatError(ValueError):
    """The file is not a readable mesh or point cloud."""


@dataclass(frozen=True)
class RawScan:
    """A scan as read from disk, in input vertex order.

    Attributes
    ----------
    vertices : (n, 3) float ndarray, mm
    faces : (m, 3) int ndarray or None
        None for a point cloud.
    path : Path or None
    """

    vertices: np.ndarray
    faces: np.ndarray | None
    path: Path | None = None


@dataclass(frozen=True)
class CleanScan:
    """A cleaned scan and the map back to the input vertices.

    Attributes
    ----------
    vertices : (k, 3) float ndarray, mm
    faces : (mc, 3) int ndarray or None
        Into ``vertices``.
    normals : (k, 3) float ndarray
        Unit normals (angle-weighted face normals, or PCA normals of a point cloud
        oriented consistently).
    input_to_clean : (n,) int ndarray
        For each input vertex, its cleaned index, or -1 when removed.
    n_input : int
    removed : dict of str -> int
        Input vertices removed, by reason.
    """

    vertices: np.ndarray
    faces: np.ndarray | None
    normals: np.ndarray
    input_to_clean: np.ndarray
    n_input: int
    removed: dict = field(default_factory=dict)


def load_scan(path) -> RawScan:
    """Read a PLY (ascii or binary), OBJ or STL mesh, or a PLY point cloud.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    RawScan
        Vertices in file order.  STL stores each triangle's corners separately: they
        come back as 3 m vertices (merged by :func:`clean_scan`).

    Raises
    ------
    ScanFormatError
        Missing, empty, truncated or non-mesh file, or one without any finite vertex.
    """
    import trimesh

    path = Path(path)
    if path.is_dir():
        raise ScanFormatError(f"{path}: is a directory, not a mesh file")
    if not path.is_file():
        raise ScanFormatError(f"{path}: no such file")
    if path.suffix.lower() not in SUFFIXES:
        raise ScanFormatError(f"{path}: unsupported format {path.suffix!r} (use PLY, OBJ or STL)")
    if path.stat().st_size == 0:
        raise ScanFormatError(f"{path}: the file is empty")
    try:
        obj = trimesh.load(path, process=False, force=None)
    except Exception as exc:  # noqa: BLE001 - trimesh raises many kinds on bad files
        raise ScanFormatError(f"{path}: cannot read it as a mesh ({type(exc).__name__}: {exc})") from None
    if isinstance(obj, trimesh.Scene):
        geoms = [g for g in obj.geometry.values() if hasattr(g, "vertices")]
        if len(geoms) != 1:
            raise ScanFormatError(f"{path}: no mesh or point cloud found" if not geoms else
                                  f"{path}: holds {len(geoms)} meshes; export one")
        obj = geoms[0]
    V = np.asarray(getattr(obj, "vertices", np.zeros((0, 3))), dtype=np.float64)
    if V.ndim != 2 or V.shape[1] != 3 or len(V) == 0:
        raise ScanFormatError(f"{path}: no vertices")
    F = getattr(obj, "faces", None)
    F = None if F is None or len(F) == 0 else np.asarray(F, dtype=np.int64)
    if F is not None and (F.ndim != 2 or F.shape[1] != 3):
        raise ScanFormatError(f"{path}: faces are not triangles")
    if path.suffix.lower() == ".ply":
        declared = _ply_counts(path)
        got = {"vertex": len(V), "face": 0 if F is None else len(F)}
        short = [f"{got[k]} of the {n} {k}s declared" for k, n in declared.items() if k in got and got[k] < n]
        if short:
            # trimesh reads a cut ASCII PLY without complaint (outside check, 2026-12-13:
            # half of a sphere's file analysed as 2537 of its 81920 faces)
            raise ScanFormatError(f"{path}: truncated: it holds only {' and '.join(short)} by its header")
    n_finite = int(np.all(np.isfinite(V), axis=1).sum())
    if n_finite == 0:
        raise ScanFormatError(f"{path}: every vertex is NaN or infinite")
    return RawScan(V, F, path)


def _ply_counts(path: Path) -> dict:
    """Element counts a PLY header declares ({'vertex': n, 'face': m, ...}); empty when the
    header cannot be read."""
    with open(path, "rb") as fh:
        head = fh.read(65536)
    end = head.find(b"end_header")
    if not head.startswith(b"ply") or end < 0:
        return {}
    counts = {}
    for line in head[:end].decode("ascii", "replace").splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[0] == "element" and parts[2].isdigit():
            counts[parts[1]] = int(parts[2])
    return counts


def wound_inward(vertices: np.ndarray, faces: np.ndarray | None) -> bool:
    """Whether a closed triangle mesh's faces are wound inward (negative enclosed volume).

    Normals, and so the sign of H, follow the winding (as in MeshLab): a closed surface
    wound inward reads H = -1/R on a sphere.  Only closed meshes (every edge shared by
    exactly two faces, consistently oriented) are judged; an open scan has no inside.

    Parameters
    ----------
    vertices : (n, 3) float ndarray
    faces : (m, 3) int ndarray or None

    Returns
    -------
    bool
    """
    if faces is None or len(faces) < 4:
        return False
    F = np.asarray(faces, np.int64)
    # closed: every edge in two faces; consistently wound: each runs it once either way
    cnt, dcnt = _edge_counts(F, int(F.max()) + 1)
    if not (np.all(cnt == 2) and np.all(dcnt == 1)):
        return False
    V = np.asarray(vertices, float)
    V = V - V.mean(axis=0)  # about the centroid: no cancellation far from the origin
    a, b, c = V[F[:, 0]].T, V[F[:, 1]].T, V[F[:, 2]].T
    volume = float(np.sum(a[0] * (b[1] * c[2] - b[2] * c[1]) + a[1] * (b[2] * c[0] - b[0] * c[2])
                          + a[2] * (b[0] * c[1] - b[1] * c[0]))) / 6.0
    return volume < 0.0


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Angle-weighted vertex normals of a triangle mesh, unit length (0 if unreferenced).

    Parameters
    ----------
    vertices : (n, 3) float ndarray
    faces : (m, 3) int ndarray
        Counter-clockwise seen from the side the normals point to.

    Returns
    -------
    (n, 3) float ndarray
    """
    V = np.asarray(vertices, float)
    F = np.asarray(faces, np.int64)
    T = V[F]
    fn = np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0])
    ln = np.linalg.norm(fn, axis=1)
    fn = fn / np.where(ln > 0, ln, 1)[:, None]
    out = np.zeros_like(V)
    for c in range(3):
        e1 = T[:, (c + 1) % 3] - T[:, c]
        e2 = T[:, (c + 2) % 3] - T[:, c]
        cosang = np.einsum("ij,ij->i", e1, e2) / np.maximum(
            np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1), 1e-300)
        ang = np.arccos(np.clip(cosang, -1, 1))
        np.add.at(out, F[:, c], fn * ang[:, None])
    ln = np.linalg.norm(out, axis=1)
    return out / np.where(ln > 0, ln, 1)[:, None]


def winding_inconsistency(faces: np.ndarray, n: int) -> float:
    """Fraction of interior edges whose two faces run them in the same direction
    (0 for a consistently oriented mesh).

    Parameters
    ----------
    faces : (m, 3) int ndarray
    n : int
        Number of vertices.

    Returns
    -------
    float
    """
    cnt, dcnt = _edge_counts(faces, n)
    interior = int((cnt == 2).sum())
    if interior == 0:
        return 0.0
    return float((dcnt > 1).sum()) / interior


def _edge_counts(faces: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """How many faces use each undirected edge, and each directed edge (face order)."""
    F = np.asarray(faces, np.int64)
    E = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    und = np.sort(E, axis=1)
    _, cnt = np.unique(und[:, 0] * n + und[:, 1], return_counts=True)
    _, dcnt = np.unique(E[:, 0] * n + E[:, 1], return_counts=True)
    return cnt, dcnt


def _knn(P, k, workers=-1):
    from scipy.spatial import cKDTree

    k = min(k + 1, len(P))
    d, i = cKDTree(P).query(P, k=k, workers=workers)
    return d[:, 1:], i[:, 1:]


def _plane_residuals(P, idx, chunk=200_000, variation=False):
    """Distance of each point to the PCA plane of its neighbours (itself excluded), and
    the plane normal; with ``variation``, also the neighbourhood's surface variation
    l0 / (l0 + l1 + l2) of its covariance's eigenvalues (Pauly et al. 2002; 0 on a plane)."""
    res = np.empty(len(P))
    nrm = np.empty((len(P), 3))
    var = np.empty(len(P))
    for s in range(0, len(P), chunk):
        Q = P[idx[s:s + chunk]]
        c = Q.mean(axis=1)
        X = Q - c[:, None, :]
        C = np.einsum("nki,nkj->nij", X, X)
        ev, vec = np.linalg.eigh(C)
        n = vec[:, :, 0]
        nrm[s:s + chunk] = n
        res[s:s + chunk] = np.abs(np.einsum("ij,ij->i", P[s:s + chunk] - c, n))
        var[s:s + chunk] = ev[:, 0] / np.maximum(ev.sum(axis=1), 1e-300)
    return (res, nrm, var) if variation else (res, nrm)


def _robust_high(x, z, floor):
    """x above both the robust z-score threshold and an absolute floor."""
    med = np.median(x)
    mad = 1.4826 * np.median(np.abs(x - med))
    return x > max(med + z * mad, floor)


#: Orientation across folds (:func:`orient_normals`): neighbours' normal lines closer than
#: this angle are oriented alike (Hoppe's rule); further apart, by the chord between them
#: when both normals have at least ``ORIENT_CHORD_MIN`` of it (a fold's two flanks).
ORIENT_DOT_DEG = 25.0
ORIENT_CHORD_MIN = 0.25
#: ... and pairs with parallel normals whose chord has more than this of both are two layers.
ORIENT_LAYER_CHORD = 0.5
#: A neighbourhood's surface variation l0 / (l0 + l1 + l2) (Pauly et al. 2002) at which its
#: PCA normal is given no weight in the propagation (an apex, where the neighbours lie on two
#: flanks and the normal can lie across the fold); 0 for a plane.
ORIENT_VARIATION_MAX = 0.05
#: ... or this many times the cloud's median variation, where noise raises it on flat parts.
ORIENT_VARIATION_NOISE = 4.0
#: An unreliable point's normal is replaced by its reliable neighbours' mean only where the
#: two differ by more than this, degrees.
ORIENT_APEX_DEG = 45.0
#: Points next to such apexes are joined to this many of their nearest like points, across
#: the apex the k-NN graph does not bridge.
ORIENT_BRIDGE_K = 48
#: ... within this many times the median distance of a point's k-th neighbour (a bridge
#: 5-7 mm long joined the two layers of a tight pleat).
ORIENT_BRIDGE_REACH = 3.0
#: The least weight of an edge's confidence where both its ends are unreliable.
ORIENT_TRUST_FLOOR = 0.1
#: Pieces are joined (:func:`_link_pieces`) up to this many; more are signed each on its own.
ORIENT_LINK_MAX_PIECES = 64


def _orient_rule(P, N, i, j):
    """Whether the normal of j is to be flipped against that of i, the confidence of the
    decision, and whether the chord decided it, for the pairs (i, j)."""
    d = P[j] - P[i]
    d /= np.linalg.norm(d, axis=1)[:, None] + 1e-300
    ndot = np.einsum("ij,ij->i", N[i], N[j])
    a = np.einsum("ij,ij->i", N[i], d)
    b = np.einsum("ij,ij->i", N[j], d)
    c_chord = np.minimum(np.abs(a), np.abs(b))
    close = np.abs(ndot) >= math.cos(math.radians(ORIENT_DOT_DEG))
    chord = ~close & (c_chord > ORIENT_CHORD_MIN)
    # across a fold the outward normals lean apart along the chord: n_i.d and n_j.d of
    # opposite signs (on a circle n_i.d = -n_j.d); the same sign means one is flipped
    flip = np.where(chord, a * b > 0, ndot < 0)
    # parallel normals with a chord far out of both tangent planes: two layers of the sheet
    # facing each other (a tight pleat), not neighbours on the surface - no evidence
    layers = close & (c_chord > ORIENT_LAYER_CHORD)
    conf = np.where(chord, c_chord, np.where(close & ~layers, np.abs(ndot), 0.0))
    return flip, conf, chord


def orient_normals(P: np.ndarray, N: np.ndarray, idx: np.ndarray, variation: np.ndarray) -> tuple:
    """Consistent orientation of unoriented normals, across sharp folds too.

    Hoppe et al. (1992) propagate the orientation along a minimum spanning tree of the k-NN
    graph weighted by 1 - |n_i.n_j|, flipping n_j where n_i.n_j < 0; across a fold of more
    than 90 deg (two flanks 65 deg below their ridge: outward normals 130 deg apart) that
    rule flips one flank (open3d's ``orient_normals_consistent_tangent_plane``: half of a
    sheet folded so, docs/scan_accuracy.md).  Here a pair whose normal lines differ by more
    than ``ORIENT_DOT_DEG`` is decided by the chord d between the points instead (the chord
    enters the rule for sharp features in the spirit of König and Gumhold 2009, "Consistent
    propagation of normal orientations in point clouds", VMV): correctly oriented, n_i.d
    and n_j.d have opposite signs (on a circle n_i.d = -n_j.d), where both have at least
    ``ORIENT_CHORD_MIN`` of it; a pair between the two (lines more than 25 deg apart, a chord
    in a tangent plane) is decided by Hoppe's rule with no confidence, and parallel normals
    whose chord leaves both tangent planes (two layers side by side) give none either.  Each
    edge's confidence (|n_i.n_j| or the smaller |n.d| / |d|) is scaled by both ends' PCA
    reliability (1 - variation / scale, floored at ``ORIENT_TRUST_FLOOR``; the scale
    ``ORIENT_VARIATION_MAX`` or ``ORIENT_VARIATION_NOISE`` times the cloud's median, so that
    noise does not make a flat sheet unreliable), so the tree avoids the apexes, whose PCA
    normals can lie across the fold.  Reliable points beside unreliable ones are joined to
    their ``ORIENT_BRIDGE_K`` nearest such points within ``ORIENT_BRIDGE_REACH`` neighbour
    distances, and such a bridge counts only through the chord rule (between the two layers
    of a hairpin it passes for neighbours with parallel lines: the review measured 50% of a
    hairpin flipped when it counted through Hoppe's).  Pieces the graph leaves apart are
    joined by their nearest points (:func:`_link_pieces`).  An unreliable point's normal is
    replaced by the mean of its reliable neighbours' where the two differ by more than
    ``ORIENT_APEX_DEG`` (at a sharp apex the flanks' bisector, as a mesh's vertex normal
    there).  Measured (tests/scan/test_scan_io.py, docs/scan_accuracy.md): straight folds
    with flanks 60-75 deg, spacing 0.3-0.6 mm, noise 0-0.15 mm: at least 99.1% of the points
    beyond 2.5 spacings from the ridge on one side (open3d: 49-51%) but one case at 75 deg
    (78%); 80 deg fails.

    Parameters
    ----------
    P : (n, 3) float ndarray, mm
    N : (n, 3) float ndarray
        Unit normals, any signs.
    idx : (n, k) int ndarray
        Each point's k nearest neighbours (itself excluded).
    variation : (n,) float ndarray
        The surface variation of each point's neighbourhood (:func:`_plane_residuals`).

    Returns
    -------
    oriented : (n, 3) float ndarray
        N with some rows negated, some unreliable points' replaced as above.
    piece : (n,) int ndarray
        The piece of each point in the tree (one piece unless :func:`_link_pieces` gave up).
    """
    import scipy.sparse as sp
    from scipy.sparse.csgraph import breadth_first_order, connected_components, minimum_spanning_tree
    from scipy.spatial import cKDTree

    n, k = idx.shape
    # reliability against the cloud's own flat parts (most of a sheet): noise alone raises
    # the variation of a plane (0.03 at noise / spacing = 1/3), an apex's is 0.1-0.2
    scale = max(ORIENT_VARIATION_MAX, ORIENT_VARIATION_NOISE * float(np.median(variation)))
    q = np.clip(1.0 - variation / scale, 0.0, 1.0)
    good = q >= 0.5
    i, j = np.repeat(np.arange(n), k), idx.ravel()
    bridge = np.zeros(len(i), bool)
    front = np.flatnonzero(good & np.any(~good[idx], axis=1))
    if len(front) > 1:
        kk = min(ORIENT_BRIDGE_K, len(front))
        reach = ORIENT_BRIDGE_REACH * float(np.median(np.linalg.norm(P[idx[:, -1]] - P, axis=1)))
        dist, bi = cKDTree(P[front]).query(P[front], k=kk, distance_upper_bound=reach)
        near = np.isfinite(dist)
        i = np.concatenate([i, np.repeat(front, kk)[near.ravel()]])
        j = np.concatenate([j, front[bi[near]]])
        bridge = np.concatenate([bridge, np.ones(int(near.sum()), bool)])
    i, j, bridge = _unique_pairs(i, j, bridge, n)
    _, conf, chord = _orient_rule(P, N, i, j)
    # a bridge counts only as a chord across a fold: between two facing layers (a hairpin,
    # a tight pleat) it is oblique enough to pass for neighbours with parallel normal lines
    conf = np.where(bridge & ~chord, 0.0, conf)
    # where both ends are unreliable the tree still prefers the likelier pairs (a tight pleat
    # is unreliable throughout), after every reliable one
    w = 1.0 - conf * (ORIENT_TRUST_FLOOR + (1.0 - ORIENT_TRUST_FLOOR) * q[i] * q[j]) + 1e-6
    i, j, w = _link_pieces(P, N, q, i, j, w, n)
    T = minimum_spanning_tree(sp.csr_matrix((w, (i, j)), shape=(n, n)))
    _, label = connected_components(T, directed=False)
    parent = np.arange(n)
    first = np.unique(label, return_index=True)[1]
    for root in first:
        order, pred = breadth_first_order(T, int(root), directed=False)
        parent[order[1:]] = pred[order[1:]]
    flip = np.zeros(n, bool)
    v = np.flatnonzero(parent != np.arange(n))
    flip[v] = _orient_rule(P, N, parent[v], v)[0]
    # parity of the flips along each point's path to its root, by pointer jumping
    up = parent.copy()
    for _ in range(max(1, math.ceil(math.log2(max(n, 2)))) + 1):
        flip ^= flip[up]
        up = up[up]
    out = np.where(flip[:, None], -N, N)
    # an apex's PCA normal can lie across the fold: where it is more than ORIENT_APEX_DEG from
    # the mean of its reliable neighbours' oriented normals, that mean instead (the flanks'
    # bisector, as a mesh's vertex normal there); elsewhere the PCA normal stays
    bad = np.flatnonzero(~good)
    m = (out[idx[bad]] * good[idx[bad]][:, :, None]).sum(axis=1)
    norm = np.linalg.norm(m, axis=1)
    ok = norm > 1e-12
    ok[ok] = np.abs(np.einsum("ij,ij->i", m[ok] / norm[ok, None], out[bad[ok]])) < math.cos(
        math.radians(ORIENT_APEX_DEG))
    out[bad[ok]] = m[ok] / norm[ok, None]
    return out, label


def _unique_pairs(i, j, flag, n):
    """The pairs (i, j) once each as (min, max), without self-pairs; a pair given with and
    without ``flag`` keeps False.  (A sort, not np.unique: 1.1 s against 0.03 s on 1.6M keys, the review measured.)"""
    key = (np.minimum(i, j).astype(np.int64) * n + np.maximum(i, j)) * 2 + flag
    key.sort()
    first = np.ones(len(key), bool)
    first[1:] = (key[1:] >> 1) != (key[:-1] >> 1)
    key = key[first]
    pair, flag = key >> 1, (key & 1).astype(bool)
    i, j = pair // n, pair % n
    keep = i != j
    return i[keep], j[keep], flag[keep]


def _link_pieces(P, N, q, i, j, w, n, max_query=200_000):
    """Join the pieces the graph leaves apart by their nearest pairs of points (open3d
    joined them through its spanning graph; a scan cut by an occlusion gap is two pieces of
    one sheet), each weighted after every edge inside a piece, so the tree uses it only to
    join.  Each piece is joined to its nearest other piece (searched from at most
    ``max_query`` of the others' points), round after round until one piece is left; with
    more than ``ORIENT_LINK_MAX_PIECES`` (a cloud of scattered bits; the scans' cleaning
    keeps at most ~50 pieces of 2% each) they are left apart."""
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    for _ in range(64):  # Boruvka's rounds: the pieces at least halve in each
        n_pieces, label = connected_components(sp.csr_matrix((w, (i, j)), shape=(n, n)), directed=False)
        if n_pieces < 2 or n_pieces > ORIENT_LINK_MAX_PIECES:  # one search per piece and round
            break
        add_i, add_j = [], []
        for p_ in range(n_pieces):
            inside = np.flatnonzero(label == p_)
            other = np.flatnonzero(label != p_)
            other = other[:: max(1, len(other) // max_query)]
            d, nn = cKDTree(P[inside]).query(P[other])
            best = int(np.argmin(d))
            add_i.append(int(inside[nn[best]]))
            add_j.append(int(other[best]))
        ai, aj = np.asarray(add_i), np.asarray(add_j)
        _, conf, _ = _orient_rule(P, N, ai, aj)
        i, j = np.concatenate([i, ai]), np.concatenate([j, aj])
        w = np.concatenate([w, 2.0 - conf * q[ai] * q[aj] + 1e-6])
    return i, j, w


def estimate_normals(points: np.ndarray, k: int = 16) -> np.ndarray:
    """Unit PCA normals of a point cloud, oriented consistently.

    Orientation propagates over the k-NN graph (:func:`orient_normals`: Hoppe et al.
    1992's spanning tree, with a chord rule across sharp folds); the global sign makes the
    normals point away from the cloud's centroid on the whole (outward on a closed or
    cap-like surface, so that a sphere reads H = +1/R), which does not depend on the scan's
    pose.  Where that is undecided (a nearly flat sheet: sum of n.(p - centroid) below 1% of
    its sum of magnitudes) the normals point along the cloud's thinnest principal axis,
    signed so that its largest component is positive.  Pieces the k-NN graph leaves apart
    are joined by their nearest points first (one orientation for a scan cut by a gap); a
    piece left over gets that global rule on its own.

    Until 2026-12-13 the sign followed the thinnest principal axis alone, whose SVD sign
    is arbitrary: the same sphere or dome came out H > 0 or H < 0 with the pose (outside
    check).  Until 2026-12-15 the propagation was open3d's
    ``orient_normals_consistent_tangent_plane``, which flipped one flank of folds sharper
    than 90 deg (half the sheet) and crashed on exactly planar clouds (Qhull).

    Parameters
    ----------
    points : (n, 3) float ndarray
    k : int
        Neighbours of the PCA and of the orientation graph.

    Returns
    -------
    (n, 3) float ndarray
    """
    P = np.asarray(points, float)
    _, idx = _knn(P, k)
    _, nrm, variation = _plane_residuals(P, idx, variation=True)
    c = P - P.mean(axis=0)
    axis = np.linalg.svd(c[:: max(1, len(P) // 20000)], full_matrices=False)[2][-1]
    axis = axis if axis[np.argmax(np.abs(axis))] > 0 else -axis
    N, piece = orient_normals(c, nrm, idx, variation)
    # each piece's sign from its sums (one pass over the points, however many pieces)
    radial = np.einsum("ij,ij->i", N, c)
    r_sum = np.bincount(piece, radial)
    by_axis = np.bincount(piece, N @ axis)
    sign = np.where(np.abs(r_sum) > 0.01 * np.bincount(piece, np.abs(radial)),
                    np.where(r_sum > 0, 1.0, -1.0), np.where(by_axis >= 0, 1.0, -1.0))
    return N * sign[piece][:, None]


def clean_scan(raw: RawScan, *, outlier_z: float = OUTLIER_Z, outlier_k: int = OUTLIER_K,
               min_component_fraction: float = MIN_COMPONENT_FRACTION) -> CleanScan:
    """Remove NaN vertices, merge duplicates, drop degenerate faces, statistical outliers
    and small disconnected pieces; compute normals.

    Outliers are vertices far from the plane of their ``outlier_k`` nearest neighbours,
    or far from the neighbours themselves, by more than a robust z-score ``outlier_z``
    (median + z x 1.4826 MAD over the scan).

    Parameters
    ----------
    raw : RawScan
    outlier_z : float
        ``inf`` disables the outlier tests.
    outlier_k : int
    min_component_fraction : float
        Pieces with fewer vertices than this fraction of the largest piece are removed.

    Returns
    -------
    CleanScan

    Raises
    ------
    ScanFormatError
        Fewer than 16 vertices survive.
    """
    V0 = np.asarray(raw.vertices, float)
    n = len(V0)
    removed = {}
    alive = np.all(np.isfinite(V0), axis=1)
    removed["non_finite"] = int(n - alive.sum())
    # duplicates -> representative (first occurrence)
    rep = np.arange(n)
    ia = np.flatnonzero(alive)
    _, first, inv = np.unique(V0[ia], axis=0, return_index=True, return_inverse=True)
    rep[ia] = ia[first[inv.ravel()]]
    dup = alive & (rep != np.arange(n))
    removed["duplicate_merged"] = int(dup.sum())
    keep = alive & ~dup  # unique vertices kept so far (input indices)
    F = None
    if raw.faces is not None:
        F = np.asarray(raw.faces, np.int64)
        okf = np.all((F >= 0) & (F < n), axis=1)
        F = F[okf]
        F = rep[F]
        okf = np.all(alive[F], axis=1)
        okf &= (F[:, 0] != F[:, 1]) & (F[:, 1] != F[:, 2]) & (F[:, 0] != F[:, 2])
        F = F[okf]
        if len(F):
            T = V0[F]
            area2 = np.linalg.norm(np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]), axis=1)
            span = float(np.ptp(V0[keep], axis=0).max()) if keep.any() else 1.0
            F = F[area2 > 1e-14 * span * span]
            removed["degenerate_faces"] = int(len(raw.faces) - len(F))
            ref = np.zeros(n, bool)
            ref[F.ravel()] = True
            removed["unreferenced"] = int((keep & ~ref).sum())
            keep &= ref
        else:
            F = None  # no usable face: treat as a point cloud
    idx_keep = np.flatnonzero(keep)
    if len(idx_keep) < 16:
        raise ScanFormatError(f"only {len(idx_keep)} usable vertices (need at least 16)")

    # statistical outliers
    n_out = 0
    if math.isfinite(outlier_z) and len(idx_keep) > outlier_k + 1:
        P = V0[idx_keep]
        d, nb = _knn(P, outlier_k)
        res, _ = _plane_residuals(P, nb)
        scale = np.median(d[:, 0]) + 1e-300
        # floors (in units of the median nearest-neighbour distance): a sharp fold's apex is
        # ~0.7 off its neighbours' plane, a boundary vertex's neighbours ~1.5x further away
        bad = _robust_high(res / scale, outlier_z, OUTLIER_MIN_RESIDUAL) | _robust_high(
            d.mean(axis=1) / np.median(d.mean(axis=1)), outlier_z, OUTLIER_MIN_DISTANCE_RATIO)
        keep[idx_keep[bad]] = False
        n_out = int(bad.sum())
    removed["outliers"] = n_out
    if F is not None:
        F = F[np.all(keep[F], axis=1)]

    # small disconnected pieces
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    idx_keep = np.flatnonzero(keep)
    local = np.full(n, -1)
    local[idx_keep] = np.arange(len(idx_keep))
    m = len(idx_keep)
    if F is not None:
        Fl = local[F]
        rows = np.concatenate([Fl[:, 0], Fl[:, 1], Fl[:, 2]])
        cols = np.concatenate([Fl[:, 1], Fl[:, 2], Fl[:, 0]])
    else:
        P = V0[idx_keep]
        d, nb = _knn(P, 8)
        lim = 4.0 * np.median(d[:, 0])
        ok = d < lim
        rows = np.repeat(np.arange(m), nb.shape[1])[ok.ravel()]
        cols = nb.ravel()[ok.ravel()]
    G = coo_matrix((np.ones(len(rows), np.int8), (rows, cols)), shape=(m, m))
    ncomp, lab = connected_components(G, directed=False)
    sizes = np.bincount(lab, minlength=ncomp)
    small = sizes[lab] < min_component_fraction * sizes.max()
    if F is not None:
        small |= np.bincount(Fl.ravel(), minlength=m) == 0
    keep[idx_keep[small]] = False
    removed["small_pieces"] = int(small.sum())

    idx_keep = np.flatnonzero(keep)
    if len(idx_keep) < 16:
        raise ScanFormatError(f"only {len(idx_keep)} vertices survive cleaning (need at least 16)")
    sv = np.linalg.svd(V0[idx_keep[:: max(1, len(idx_keep) // 20000)]] - V0[idx_keep].mean(axis=0),
                       compute_uv=False)
    if not sv[1] > 1e-6 * sv[0]:
        raise ScanFormatError("the points lie on a line, not on a surface")
    local = np.full(n, -1)
    local[idx_keep] = np.arange(len(idx_keep))
    input_to_clean = np.where(alive, local[rep], -1)
    V = V0[idx_keep]
    if F is not None:
        F = local[F[np.all(keep[F], axis=1)]]
        Nrm = vertex_normals(V, F)
        bad = winding_inconsistency(F, len(V))
        if bad > 0.001:
            # fused scans from different tools, or a broken export: vertex normals cancel on
            # the seams; PCA normals with one propagated orientation (the majority's side)
            Npca = estimate_normals(V)
            Nrm = Npca if np.sum(np.einsum("ij,ij->i", Npca, Nrm)) >= 0 else -Npca
            removed["reoriented_normals"] = int(round(bad * len(F)))
    else:
        Nrm = estimate_normals(V)
    return CleanScan(V, F, Nrm, input_to_clean, n, removed)


def to_input_order(values: np.ndarray, input_to_clean: np.ndarray) -> np.ndarray:
    """Scatter per-cleaned-vertex values back to input vertex order (NaN for removed).

    Parameters
    ----------
    values : (k, ...) float ndarray
    input_to_clean : (n,) int ndarray
        From :class:`CleanScan`.

    Returns
    -------
    (n, ...) float ndarray
    """
    values = np.asarray(values, float)
    out = np.full((len(input_to_clean),) + values.shape[1:], np.nan)
    ok = input_to_clean >= 0
    out[ok] = values[input_to_clean[ok]]
    return out
