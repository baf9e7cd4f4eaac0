"""APSS curvature: algebraic point set surfaces, as MeshLab's "Colorize curvature (APSS)".

For every vertex an algebraic sphere s_u(x) = u_c + u_l.x + u_q |x|^2 is fitted to the
weighted neighbourhood with normal constraints (Guennebaud & Gross 2007, closed form of
Guennebaud, Germann & Gross 2008); the vertex is projected on the MLS surface by
iterating "fit the sphere at y, project the vertex on it"; the curvature is the
Weingarten map of the implicit MLS function f(x) = u_c(x) + u_l(x).x + u_q(x)|x|^2
whose coefficients depend on x through the weights, differentiated exactly (forward
mode, second order).  Written from the published formulas and the notes in
``shared/research/scan-apss.md`` (Ponca's ``OrientedSphereFit`` is the same closed form);
no MeshLab code.

Behaviour kept from MeshLab so that ``filter_scale`` means the same thing there:

* per-point radius r_i = d16 / 2 (d16: distance to the 16th nearest point, the point
  itself counted);
* neighbour p_i of x when |x - p_i| < h_i = filter_scale * r_i (the *neighbour's*
  radius), weight w_i = (1 - d^2 / h_i^2)^4;
* spherical parameter beta = 1, at most 15 projection iterations.

Differences, on purpose: normals are unit length (MeshLab uses its stored angle-weighted
normals, |n| ~ 2 pi, which only matters near boundaries and irregular vertices); the
projection stops when the step is below ``tol`` times the point radius (MeshLab's
intended test, disabled there by a bug, changes curvature by < 1e-6 relative); the
plane/sphere switch is relative to the support size rather than an absolute 1e-7;
``mean`` is H = (k1 + k2)/2 (MeshLab's "Mean" is k1 + k2 = 2 H).

Sign: H > 0 where the surface bends away from its normals (a sphere with outward normals
has H = +1/R).

References
----------
Guennebaud, G. & Gross, M. (2007). Algebraic point set surfaces. ACM TOG 26(3), 23.
doi:10.1145/1276377.1276406
Guennebaud, G., Germann, M. & Gross, M. (2008). Dynamic sampling and rendering of
algebraic point set surfaces. Computer Graphics Forum 27(2), 653-662.
doi:10.1111/j.1467-8659.2008.01163.x
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import _apss_kernel as _k

__all__ = ["Curvature", "point_radii", "apss_curvature"]

#: Neighbour rank (the point itself counted) whose distance, halved, is the point radius.
RADIUS_NEIGHBOUR = 16
#: MeshLab's maximum number of projection iterations.
MAX_ITERATIONS = 15
#: Projection stop: step below this times the point radius (MeshLab's intended 1e-4).
PROJECTION_TOL = 1e-4
#: A vertex whose support holds fewer points than this gets NaN curvature.
MIN_NEIGHBOURS = 6


@dataclass(frozen=True)
class Curvature:
    """Per-vertex APSS curvature; NaN where not computed or the fit failed.

    Attributes
    ----------
    mean : (n,) float ndarray, 1/length
        H = (k1 + k2) / 2, positive where the surface bends away from the normals.
    gaussian : (n,) float ndarray, 1/length^2
        K = k1 k2.
    k1, k2 : (n,) float ndarray, 1/length
        Principal curvatures, k1 >= k2.
    normal : (n, 3) float ndarray
        Unit normal of the MLS surface at the projected point.
    projected : (n, 3) float ndarray
        The vertex projected on the MLS surface.
    support : (n,) float ndarray, length
        Support radius h_i = filter_scale * r_i of each vertex.
    n_neighbours : (n,) int ndarray
        Points inside the support at the projected point.
    centroid_offset : (n,) float ndarray
        Tangential distance from the projected point to the weighted centroid of its
        neighbours, divided by the support: ~0 inside a surface, >~ 0.1 near an open
        boundary or a hole, where APSS is biased.
    iterations : (n,) int ndarray
        Projection iterations used (0 where interpolated or not computed).
    filter_scale : float or None
        None when a fixed support was given.
    evaluated : (n,) bool ndarray
        Where APSS itself ran; elsewhere (with ``eval_spacing``) the values are
        interpolated from the nearest evaluated vertices.
    tracing : Curvature or None
        With ``eval_spacing``: the map evaluated at the voxel representatives only and
        interpolated everywhere else (the map before the steep vertices are evaluated), on
        which analyze-scan's crease tracer and trust mask were measured and tuned; None
        otherwise.  Tracing the crease on the refined map was measured and not adopted:
        R of one of five simulated N=5 l=70 w=10 scans 5.2% off without a refusal (all five
        refused on this map), ``docs/scan_accuracy.md``.
    """

    mean: np.ndarray
    gaussian: np.ndarray
    k1: np.ndarray
    k2: np.ndarray
    normal: np.ndarray
    projected: np.ndarray
    support: np.ndarray
    n_neighbours: np.ndarray
    centroid_offset: np.ndarray
    iterations: np.ndarray
    filter_scale: float | None
    evaluated: np.ndarray
    tracing: Curvature | None = None

    @property
    def mean_meshlab(self) -> np.ndarray:
        """MeshLab's APSS "Mean" output, k1 + k2 = 2 H."""
        return 2.0 * self.mean


def point_radii(points: np.ndarray, k: int = RADIUS_NEIGHBOUR) -> np.ndarray:
    """MeshLab's per-point radius: half the distance to the k-th nearest point.

    Parameters
    ----------
    points : (n, 3) float ndarray
    k : int
        Neighbour rank, the point itself counted (MeshLab: 16).

    Returns
    -------
    (n,) float ndarray
        Same length unit as ``points``.

    Notes
    -----
    Exact k-th nearest distances from a grid search on all cores that widens until the k-th
    distance is within the searched block (``scan._apss_kernel.knn``), on cells of 1.5 x an
    estimate of that distance; equal to scipy's ``cKDTree.query`` (tests/scan/test_apss.py),
    which took 0.18 / 1.7 s against 0.07 / 0.9 s on a noisy torus of 100k / 1M vertices.
    """
    P = np.ascontiguousarray(points, dtype=float)
    n = len(P)
    k = min(int(k), n)
    if k <= 1:
        return np.zeros(n)
    order, starts, dims, lo, cell = _cells(P, _knn_cell(P, k))
    Ps = P[order]
    d = np.empty(n)
    d[order] = _k.knn(Ps, Ps, starts, dims, lo, cell, k, True)[0][:, 0]
    return 0.5 * d


def _knn_cell(P: np.ndarray, k: int, max_cells_per_point: float = 8.0) -> float:
    """Cell size for a k-th-neighbour search: 1.5 x the distance from 2048 probe points to the
    nearest of a random 1/k of the points (about the k-th nearest distance at uniform
    density), no smaller than a grid of ``max_cells_per_point`` cells per point allows."""
    from scipy.spatial import cKDTree

    n = len(P)
    span = np.ptp(P, axis=0)
    floor = float(np.prod(np.maximum(span, 1e-12 * max(span.max(), 1e-300)))
                  / (max_cells_per_point * n)) ** (1.0 / 3.0)
    perm = np.random.default_rng(0).permutation(n)
    m = max(n // k, 1)
    sub, probes = perm[:m], perm[m:m + 2048]
    est = 0.0
    if len(probes):
        est = float(np.median(cKDTree(P[sub]).query(P[probes], k=1)[0]))
    cell = max(1.5 * est, floor)
    return cell if cell > 0 else 1.0


def _cells(P: np.ndarray, cell: float, max_cells: int = 64_000_000):
    """Sort points into cubic cells of side ``cell``: -> (order, starts, dims, lo, cell), cell c
    holding the points order[starts[c]:starts[c + 1]] (row-major cell index)."""
    lo = P.min(axis=0) - 1e-9 * cell
    dims = np.maximum(np.ceil((P.max(axis=0) - lo) / cell).astype(np.int64), 1)
    ncell = int(dims.prod())
    if ncell > max_cells:
        raise ValueError("support too small for the extent of the points (grid too large)")
    ijk = np.minimum(((P - lo) / cell).astype(np.int64), dims - 1)
    key = (ijk[:, 0] * dims[1] + ijk[:, 1]) * dims[2] + ijk[:, 2]
    starts = np.zeros(ncell + 1, dtype=np.int64)
    np.cumsum(np.bincount(key, minlength=ncell), out=starts[1:])
    return _k.counting_order(key, starts), starts, dims, lo, float(cell)


def apss_curvature(
    points: np.ndarray,
    normals: np.ndarray,
    *,
    filter_scale: float = 10.0,
    support: float | None = None,
    radii: np.ndarray | None = None,
    where: np.ndarray | None = None,
    tol: float = PROJECTION_TOL,
    max_iterations: int = MAX_ITERATIONS,
    beta: float = 1.0,
    eval_spacing: float | None = None,
) -> Curvature:
    """APSS mean, Gaussian and principal curvatures at the points.

    Parameters
    ----------
    points : (n, 3) float ndarray
        Surface samples (mesh vertices), any length unit (mm in creaselab).
    normals : (n, 3) float ndarray
        Consistently oriented normals (normalised here).
    filter_scale : float
        MeshLab's "MLS - Filter scale": support h_i = filter_scale * r_i in units of
        the point radius r_i (:func:`point_radii`).  Default 10, the paper's setting.
    support : float, optional
        A fixed support radius in the length unit instead (overrides filter_scale).
    radii : (n,) float ndarray, optional
        Precomputed point radii.
    where : (n,) bool ndarray, optional
        Compute only at these points (all points still serve as samples); NaN elsewhere.
    tol : float
        Projection stop, in units of the point radius.
    max_iterations : int
        Projection iterations (MeshLab: 15).
    beta : float
        Spherical parameter: 1 sphere fit (default), 0 plane fit.
    eval_spacing : float, optional
        Run APSS only at one vertex per voxel of ``eval_spacing`` x the median support
        and interpolate the others (inverse-distance weights over the 6 nearest evaluated
        vertices).  The curvature map cannot resolve details finer than the support, so
        0.2-0.25 evaluates ~1/5 of the vertices of an s = 10 map of a smooth surface at a
        measured accuracy cost below the noise (``docs/scan_accuracy.md``).  Vertices whose
        evaluated neighbours' H differ by more than ``REFINE_SPREAD`` x the 95th percentile
        of |H| and by more than ``REFINE_LOCAL`` x their largest |H| (a crease's ridge, not
        noise) are evaluated too: 63-86% of the vertices of generated accordion scans,
        none extra on a noisy sphere or torus.  Default: every vertex (as MeshLab).

    Returns
    -------
    Curvature

    Raises
    ------
    ValueError
        On malformed input.
    """
    P = np.ascontiguousarray(points, dtype=np.float64)
    Nn = np.ascontiguousarray(normals, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] != 3:
        raise ValueError(f"points must be (n, 3), got shape {P.shape}")
    if Nn.shape != P.shape:
        raise ValueError(f"normals must have the shape of points {P.shape}, got {Nn.shape}")
    n = len(P)
    if n < RADIUS_NEIGHBOUR:
        raise ValueError(f"need at least {RADIUS_NEIGHBOUR} points, got {n}")
    if not (np.all(np.isfinite(P)) and np.all(np.isfinite(Nn))):
        raise ValueError("points and normals must be finite (clean the scan first)")
    if support is None and not (filter_scale > 0 and math.isfinite(filter_scale)):
        raise ValueError(f"filter_scale must be a positive number, got {filter_scale}")
    if support is not None and not (support > 0 and math.isfinite(support)):
        raise ValueError(f"support must be a positive length, got {support}")
    nl = np.linalg.norm(Nn, axis=1)
    if np.any(nl == 0):
        raise ValueError("normals must be non-zero")
    Nn = Nn / nl[:, None]
    r = point_radii(P) if radii is None else np.asarray(radii, dtype=float)
    if support is not None:
        h = np.full(n, float(support))
        fs = None
    else:
        h = float(filter_scale) * r
        fs = float(filter_scale)
    if where is None:
        where = np.ones(n, bool)
    else:
        where = np.asarray(where, dtype=bool)
        if where.shape != (n,):
            raise ValueError(f"where must be a (n,) bool mask, got shape {where.shape}")
    evaluate = where.copy()
    if eval_spacing is not None:
        if not (eval_spacing > 0 and math.isfinite(eval_spacing)):
            raise ValueError(f"eval_spacing must be positive, got {eval_spacing}")
        evaluate = where & _voxel_representatives(P, eval_spacing * float(np.median(h)))
    where_idx = np.flatnonzero(evaluate).astype(np.int64)

    grid = _grid(P, h, 2 if np.median(h) > FINE_CELLS_ABOVE * np.median(r) else 1)
    inv = np.empty(n, dtype=np.int64)
    inv[grid.order] = np.arange(n)
    table = _k.point_table(P, Nn, h, grid.order)
    mean = np.full(n, np.nan)
    gauss = np.full(n, np.nan)
    K1 = np.full(n, np.nan)
    K2 = np.full(n, np.nan)
    normal = np.full((n, 3), np.nan)
    proj = np.full((n, 3), np.nan)
    nn = np.zeros(n, dtype=np.int64)
    co = np.full(n, np.nan)
    it = np.zeros(n, dtype=np.int64)

    def run_at(vertices):
        q = np.sort(inv[vertices])  # query in cell order for locality
        out = _k.apss_all(
            table, r[grid.order], grid.starts, grid.dims, grid.lo, grid.cell,
            grid.reach, grid.hcell, q,
            grid.capacity, float(tol), int(max_iterations), float(beta), MIN_NEIGHBOURS,
        )
        Hq, Kq, k1q, k2q, nq, yq, nnb, off, iters = out
        idx = grid.order[q]
        mean[idx], gauss[idx], K1[idx], K2[idx] = Hq, Kq, k1q, k2q
        normal[idx], proj[idx], nn[idx], co[idx], it[idx] = nq, yq, nnb, off, iters

    run_at(where_idx)
    rest = where & ~evaluate
    tracing = None
    if rest.any():
        spread, peak = _interpolate(P, evaluate & np.isfinite(mean), rest, mean, (mean, gauss, K1, K2, co),
                                    normal, nn)
        tracing = Curvature(mean.copy(), gauss.copy(), K1.copy(), K2.copy(), normal.copy(), proj.copy(), h,
                            nn.copy(), co.copy(), it.copy(), fs, evaluate.copy())
        # where the evaluated neighbours disagree (a crease's ridge of H, a boundary), the
        # interpolation is no estimate: evaluate those vertices too (an outside check,
        # 2026-12-13, found the interpolated map of an accordion scan 3e-3 1/mm off in the
        # median, 1.7e-2 at the 95th percentile, against p95 |H| = 0.14)
        ok = np.isfinite(mean) & evaluate
        scale = float(np.percentile(np.abs(mean[ok]), 95)) if ok.any() else 0.0
        # ... and by more than half their largest |H|: not where they differ by H's noise (a
        # sphere with 0.5% noise: 0.17 -> 0.36 of the vertices evaluated on the first
        # criterion alone, for no gain: the interpolation averages that noise)
        limit = np.maximum(REFINE_SPREAD * scale, REFINE_LOCAL * peak)
        steep = np.flatnonzero(rest)[spread > limit] if scale > 0 else np.zeros(0, np.int64)
        if len(steep):
            run_at(steep.astype(np.int64))
            evaluate = evaluate.copy()
            evaluate[steep] = True
        interp = rest & ~evaluate
        # H and K from the interpolated principal curvatures, so that K = k1 k2 and H^2 >= K
        mean[interp] = 0.5 * (K1[interp] + K2[interp])
        gauss[interp] = K1[interp] * K2[interp]
    return Curvature(mean, gauss, K1, K2, normal, proj, h, nn, co, it, fs, evaluate, tracing)


@dataclass(frozen=True)
class _Grid:
    """Points sorted into cubic cells: cell c holds the points order[starts[c]:starts[c + 1]];
    every candidate of a gather lies within ``reach`` cells of the gather centre's cell."""

    order: np.ndarray
    starts: np.ndarray
    dims: np.ndarray
    lo: np.ndarray
    cell: float
    reach: int
    hcell: np.ndarray
    capacity: int


#: Gather cells of half the gather radius when the median support exceeds this many point
#: radii, else of the whole radius.  Measured (noisy 100k torus, minimum of 3 runs, seconds
#: for 1 / 2 / 3 cells per radius): s = 2: 0.20 / 0.24 / 0.40, s = 5: 0.27 / 0.27 / 0.31,
#: s = 7: 0.35 / 0.38 / 0.39, s = 10: 0.56 / 0.53 / 0.54, s = 14: 1.07 / 0.87 / 0.89.
FINE_CELLS_ABOVE = 8.0

#: With ``eval_spacing``: a vertex whose evaluated neighbours' H spread by more than this
#: fraction of the 95th percentile of |H| is evaluated rather than interpolated.
REFINE_SPREAD = 0.1
#: ... and by more than this fraction of their largest |H| (noise is a smaller fraction).
REFINE_LOCAL = 0.5


def _grid(P: np.ndarray, h: np.ndarray, split: int = 1) -> _Grid:
    """Cells of (1 + gather margin) x the largest support / ``split``, with each cell's largest
    support (``hcell``) and the most points any block of (2 split + 1)^3 cells holds
    (``capacity``, the size of a gather buffer)."""
    order, starts, dims, lo, cell = _cells(P, (1.0 + _k.GATHER_MARGIN) * float(h.max()) / split)
    counts = np.diff(starts)
    full = np.flatnonzero(counts)
    hcell = np.zeros(len(counts))
    hcell[full] = np.maximum.reduceat(h[order], starts[full])
    box = counts.reshape(tuple(dims))
    for ax in range(3):  # windowed sum over 2 split + 1 cells along each axis
        c = np.cumsum(np.pad(box, [(split + 1, split) if a == ax else (0, 0) for a in range(3)]), axis=ax)
        n = box.shape[ax]
        box = np.take(c, np.arange(2 * split + 1, 2 * split + 1 + n), axis=ax) - np.take(c, np.arange(n), axis=ax)
    return _Grid(order, starts, dims, lo, cell, int(split), hcell, max(int(box.max()), 1))


def _voxel_representatives(P: np.ndarray, voxel: float) -> np.ndarray:
    """One point per occupied voxel (the first in input order) -> (n,) bool mask."""
    ijk = np.floor((P - P.min(axis=0)) / voxel).astype(np.int64)
    dims = ijk.max(axis=0) + 1
    key = (ijk[:, 0] * dims[1] + ijk[:, 1]) * dims[2] + ijk[:, 2]  # 1-D: a faster unique than rows
    _, first = np.unique(key, return_index=True)
    m = np.zeros(len(P), bool)
    m[first] = True
    return m


def _interpolate(P, src, dst, H, scalars, normal, nn, k=6):
    """Inverse-distance interpolation of per-vertex values from src to dst vertices; returns,
    per dst vertex, the spread (max - min) of ``H`` over its k source vertices and their
    largest |H|."""
    si = np.flatnonzero(src)
    di = np.flatnonzero(dst)
    if len(si) == 0:
        return np.zeros(len(di)), np.zeros(len(di))
    k = min(k, len(si))
    S = P[si]
    order, starts, dims, lo, cell = _cells(S, _knn_cell(S, k))
    d, j = _k.knn(P[di], S[order], starts, dims, lo, cell, k, False)
    j = order[j]
    w = 1.0 / (d + 1e-12 * (d.max() + 1.0)) ** 2
    w /= w.sum(axis=1, keepdims=True)
    for arr in scalars:
        arr[di] = np.einsum("ij,ij->i", w, arr[si][j])
    nrm = np.einsum("ij,ijk->ik", w, normal[si][j])
    normal[di] = nrm / np.linalg.norm(nrm, axis=1, keepdims=True)
    nn[di] = nn[si][j[:, 0]]
    Hs = H[si][j]
    return Hs.max(axis=1) - Hs.min(axis=1), np.abs(Hs).max(axis=1)
