"""Polylines: arc length, resampling, kinks (vertices), turning angles and Eq. 1.

The central crease of a folded accordion is a chain of N+1 straight segments joined
at N vertices, each turning by an angle dtheta_i.  Knowing N, the optimal
partition of the ordered points into exactly N+1 straight pieces (dynamic
programming over total-least-squares line costs) recovers the turning angles to
0.24 deg RMS at 0.25 px noise, where Douglas-Peucker finds the right vertex
count in at most 81% of trials (``shared/research/photo-and-circle-fits.md``).

References
----------
Bellman, R. (1961). On the approximation of curves by line segments using dynamic
programming. Commun. ACM 4(6), 284. doi:10.1145/366573.366611
Jules, T., Lechenault, F. & Adda-Bedia, M. Curving origami with mechanical
frustration, Eq. 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "arc_length",
    "densify",
    "even_sampling",
    "resample",
    "turning_angles",
    "Segmentation",
    "segmentation_from_breaks",
    "segment_polyline",
    "tls_line",
    "detect_vertices",
    "kappa_discrete",
]

#: Largest number of points the segmentation works on (its cost is O(n^2) memory);
#: denser curves are resampled uniformly in arc length first.
MAX_SEGMENTATION_POINTS = 1500


def arc_length(points: np.ndarray) -> np.ndarray:
    """Cumulative arc length along an ordered polyline.

    Parameters
    ----------
    points : (n, d) float ndarray

    Returns
    -------
    (n,) float ndarray
        0 at the first point, total length at the last (input units).
    """
    P = np.asarray(points, dtype=float)
    seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(seg)])


def resample(points: np.ndarray, n: int) -> np.ndarray:
    """Resample an ordered polyline at n points equally spaced in arc length.

    Parameters
    ----------
    points : (m, d) float ndarray, m >= 2
    n : int, >= 2

    Returns
    -------
    (n, d) float ndarray
        Includes both end points.
    """
    P = np.asarray(points, dtype=float)
    if P.ndim != 2 or P.shape[0] < 2:
        raise ValueError(f"points must be (m, d) with m >= 2, got shape {P.shape}")
    s = arc_length(P)
    if s[-1] <= 0:
        raise ValueError("polyline has zero length")
    keep = np.concatenate([[True], np.diff(s) > 0])
    s, P = s[keep], P[keep]
    t = np.linspace(0.0, s[-1], int(n))
    return np.column_stack([np.interp(t, s, P[:, j]) for j in range(P.shape[1])])


def densify(points: np.ndarray, per_segment: int = 20) -> np.ndarray:
    """Insert points along each segment of a polyline, keeping its nodes.

    The paper's R is the best-fit circle of the *densely sampled* crease; a mesh's
    crease nodes (e.g. only the vertices on a coarse mesh) weight the kinks too much
    (the vertex circle R_v instead of R_v (1 - phi^2/12)).

    Parameters
    ----------
    points : (m, d) float ndarray
    per_segment : int
        Points per segment (the segment's start included, its end not).

    Returns
    -------
    ((m - 1) * per_segment + 1, d) float ndarray
    """
    P = np.asarray(points, dtype=float)
    if P.shape[0] < 2:
        return P.copy()
    t = np.arange(per_segment) / per_segment
    D = (P[:-1, None, :] + t[None, :, None] * (P[1:] - P[:-1])[:, None, :]).reshape(-1, P.shape[1])
    return np.vstack([D, P[-1:]])


def even_sampling(points: np.ndarray, per_step: int = 4) -> np.ndarray:
    """Resample a polyline evenly in arc length, ``per_step`` points per median segment.

    The paper's R is the best-fit arc to a crease *curve*; a fit to unevenly spaced points
    (gaps where measurements were dropped, graded meshes) weights some stretches more.

    Parameters
    ----------
    points : (m, d) float ndarray, m >= 2
    per_step : int
        Points per median segment length of the input.

    Returns
    -------
    (n, d) float ndarray, n >= m
    """
    P = np.asarray(points, dtype=float)
    seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
    step = float(np.median(seg[seg > 0])) / per_step if np.any(seg > 0) else 0.0
    if step <= 0:
        raise ValueError("polyline has zero length")
    return resample(P, max(len(P), int(math.ceil(seg.sum() / step)) + 1))


def turning_angles(vertices: np.ndarray) -> np.ndarray:
    """Signed turning angles at the interior points of a 2D polyline.

    Parameters
    ----------
    vertices : (m, 2) float ndarray, m >= 3
        Ordered polyline points (e.g. end, vertex_1 .. vertex_N, end).

    Returns
    -------
    (m - 2,) float ndarray, radians
        Angle from segment i to segment i+1, positive counter-clockwise in the
        (x, y) frame of the input (clockwise on screen for image coordinates with y
        down); 0 where the polyline goes straight on.
    """
    V = np.asarray(vertices, dtype=float)
    if V.ndim != 2 or V.shape[1] != 2:
        raise ValueError(f"vertices must be (m, 2), got shape {V.shape}")
    if V.shape[0] < 3:
        return np.zeros(0)
    d = np.diff(V, axis=0)
    a, b = d[:-1], d[1:]
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    dot = np.einsum("ij,ij->i", a, b)
    return np.arctan2(cross, dot)


@dataclass(frozen=True)
class Segmentation:
    """Partition of an ordered 2D polyline into straight pieces.

    Attributes
    ----------
    breaks : (k+1,) int ndarray
        Index of the first point of each piece, and n at the end.
    points : (n, 2) float ndarray
        The points that were segmented (after any resampling).
    origins, directions : (k, 2) float ndarray
        A point and a unit direction (oriented along the polyline) of each
        piece's total-least-squares line.
    vertices : (k-1, 2) float ndarray
        Intersections of consecutive lines: the kinks.
    ends : (2, 2) float ndarray
        The first and last points projected on the first and last lines.
    turning_angles : (k-1,) float ndarray, radians
        Signed angle from piece i to piece i+1 (counter-clockwise positive).
    turning_angle_std : (k-1,) float ndarray, radians
        Standard error of each turning angle from the lines' residuals.
    rss : float
        Sum of squared orthogonal residuals.
    rss_by_count : (kmax,) float ndarray
        Optimal residual for 1..kmax pieces (from the same dynamic programme).
    """

    breaks: np.ndarray
    points: np.ndarray
    origins: np.ndarray
    directions: np.ndarray
    vertices: np.ndarray
    ends: np.ndarray
    turning_angles: np.ndarray
    turning_angle_std: np.ndarray
    rss: float
    rss_by_count: np.ndarray

    @property
    def polyline(self) -> np.ndarray:
        """(k+1, 2) float ndarray: first end, the vertices, last end."""
        return np.vstack([self.ends[:1], self.vertices, self.ends[1:]])


def _prefix(P: np.ndarray):
    x, y = P[:, 0], P[:, 1]
    z = np.zeros(1)
    return [np.concatenate([z, np.cumsum(v)]) for v in (np.ones_like(x), x, y, x * x, y * y, x * y)]


def _line_costs(P: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """C[L_idx, i] = TLS residual of the piece of ``lengths[L_idx]`` points starting at i
    (inf where it would run past the end).  Prefix sums make each cost O(1)."""
    S = _prefix(P)
    n = P.shape[0]
    i = np.arange(n)[None, :]
    Lm = lengths[:, None]
    j = np.minimum(i + Lm, n)  # exclusive end
    cnt, sx, sy, sxx, syy, sxy = (s[j] - s[i] for s in S)
    with np.errstate(invalid="ignore", divide="ignore"):
        mx, my = sx / cnt, sy / cnt
        a = sxx - cnt * mx * mx
        c = syy - cnt * my * my
        b = sxy - cnt * mx * my
        lam = 0.5 * (a + c) - np.sqrt(0.25 * (a - c) ** 2 + b * b)
    return np.where(i + Lm <= n, np.maximum(lam, 0.0), np.inf)


def tls_line(Q: np.ndarray):
    """Total-least-squares line through points: (centroid, unit direction oriented from
    the first point towards the last, residual sum of squares).

    Parameters
    ----------
    Q : (n, d) float ndarray, n >= 2
    """
    c = Q.mean(axis=0)
    _, s, Vt = np.linalg.svd(Q - c, full_matrices=False)
    d = Vt[0]
    if np.dot(Q[-1] - Q[0], d) < 0:
        d = -d
    # the squared distances to the line: every singular value but the first (in 3D both
    # directions across the line; the second alone left out the third's share)
    rss = float(np.sum(s[1:] ** 2))
    return c, d, rss


def segment_polyline(
    points: np.ndarray,
    n_pieces: int,
    *,
    min_fraction: float = 0.5,
    trim: float = 0.1,
    kmax: int | None = None,
    max_fraction: float | None = 2.5,
) -> Segmentation:
    """Optimal partition of an ordered 2D polyline into exactly ``n_pieces`` lines.

    Parameters
    ----------
    points : (n, 2) float ndarray
        Ordered, roughly evenly spaced points (e.g. a sampled crease).
    n_pieces : int
        Number of straight pieces (N + 1 for an accordion with N vertices).
    min_fraction : float
        Each piece holds at least ``min_fraction * n / max(n_pieces, kmax)`` points.
    trim : float
        Fraction of each piece's points dropped at both of its ends before its line
        is refitted (points next to a kink are rounded by blur and resampling).
    kmax : int, optional
        Also report the optimal residual for every count up to ``kmax`` pieces.
    max_fraction : float or None
        With a known count (no ``kmax``), each piece holds at most ``max_fraction``
        times the mean number of points per piece (None: no bound).  An accordion's
        pieces are all w long, so 2.5 never binds on a real crease; it keeps the
        dynamic programme O(n^2 / k) instead of O(n^2).

    Returns
    -------
    Segmentation

    Raises
    ------
    ValueError
        Bad shapes, or too few points for the number of pieces.
    """
    P = np.asarray(points, dtype=float)
    if P.ndim != 2 or P.shape[1] != 2:
        raise ValueError(f"points must be (n, 2), got shape {P.shape}")
    if not np.all(np.isfinite(P)):
        raise ValueError("points contain NaN or inf")
    if n_pieces < 1:
        raise ValueError(f"n_pieces must be >= 1, got {n_pieces}")
    if P.shape[0] > MAX_SEGMENTATION_POINTS:
        P = resample(P, MAX_SEGMENTATION_POINTS)
    n = P.shape[0]
    K = max(n_pieces, kmax or 0)
    min_pts = max(3, int(min_fraction * n / K))
    if n < 2 * n_pieces or min_pts * n_pieces > n:
        raise ValueError(f"{n} points are too few for {n_pieces} straight pieces")
    # Piece lengths allowed: >= min_pts; with a known count at most max_fraction times
    # the mean (bounds the work to a band instead of all n^2 pieces).
    max_pts = n if (kmax or max_fraction is None) else min(n, int(max_fraction * n / n_pieces) + 1)
    lengths = np.arange(min_pts, max_pts + 1)
    C = _line_costs(P, lengths)  # (n_lengths, n) by start
    # F[k, j]: best cost of points 0..j in k+1 pieces; arg[k, j]: start of last piece.
    F = np.full((K, n), np.inf)
    arg = np.zeros((K, n), dtype=np.int64)
    first = lengths - 1 < n
    F[0, lengths[first] - 1] = C[first, 0]
    for k in range(1, K):
        best = np.full(n, np.inf)
        best_start = np.zeros(n, dtype=np.int64)
        for li, L in enumerate(lengths):
            # piece [j-L+1, j] after a partition of [0, j-L]
            if L >= n:
                break
            cand = F[k - 1, : n - L] + C[li, 1 : n - L + 1]
            tgt = best[L:]
            upd = cand < tgt
            tgt[upd] = cand[upd]
            bs = best_start[L:]
            bs[upd] = (np.arange(1, n - L + 1))[upd]
        F[k] = best
        arg[k] = best_start
    rss_by_count = F[:, n - 1].copy()
    if not np.isfinite(F[n_pieces - 1, n - 1]):
        raise ValueError(f"{n} points are too few for {n_pieces} straight pieces")
    # Backtrack the starts.
    starts = []
    j = n - 1
    for k in range(n_pieces - 1, -1, -1):
        i = int(arg[k, j]) if k > 0 else 0
        starts.append(i)
        j = i - 1
    starts = starts[::-1]
    return segmentation_from_breaks(P, np.array([*starts, n]), trim=trim, rss_by_count=rss_by_count)


def segmentation_from_breaks(points: np.ndarray, breaks, *, trim: float = 0.1,
                             rss_by_count: np.ndarray | None = None) -> Segmentation:
    """The straight pieces, kinks and turning angles of a polyline whose pieces are known.

    Parameters
    ----------
    points : (n, 2) float ndarray
    breaks : (k+1,) int array-like, or (k, 2)
        Index of the first point of each piece, and n at the end (increasing; each piece
        at least 3 points).  :func:`segment_polyline` finds them; a simulation knows them
        (its vertices' rest positions).  Or each piece's [start, stop) indices, increasing
        and covering 0 to n, where neighbours may share a point (a node at a kink, which
        belongs to both lines: with contiguous pieces it would tip one of them).
    trim : float
        As in :func:`segment_polyline`.
    rss_by_count : ndarray, optional
        Stored on the result (default: the one residual of these k pieces).

    Returns
    -------
    Segmentation
    """
    P = np.asarray(points, dtype=float)
    breaks = np.asarray(breaks, dtype=np.int64)
    n = P.shape[0]
    pieces = breaks if breaks.ndim == 2 else np.column_stack([breaks[:-1], breaks[1:]]) if breaks.ndim == 1 else None
    if (P.ndim != 2 or P.shape[1] != 2 or pieces is None or pieces.shape[1:] != (2,) or len(pieces) < 1
            or pieces[0, 0] != 0 or pieces[-1, 1] != n or np.any(pieces[:, 1] - pieces[:, 0] < 3)
            or np.any(np.diff(pieces, axis=0) <= 0) or np.any(pieces[1:, 0] > pieces[:-1, 1])):
        raise ValueError(f"breaks must run from 0 to {n} with pieces of at least 3 points, got {breaks.tolist()}")
    breaks = np.append(pieces[:, 0], n)
    origins, dirs, sig_theta = [], [], []
    rss = 0.0
    for a, b in pieces:
        Q = P[a:b]
        cut = int(trim * len(Q))
        Qt = Q[cut: len(Q) - cut] if len(Q) - 2 * cut >= 3 else Q
        c, d, r = tls_line(Qt)
        origins.append(c)
        dirs.append(d)
        _, _, r_all = tls_line(Q)
        rss += r_all
        # Standard error of the line's angle: sigma / sqrt(sum of squared abscissae).
        m = len(Qt)
        s_along = (Qt - c) @ d
        sig2 = r / max(m - 2, 1)
        sig_theta.append(math.sqrt(sig2 / max(float(s_along @ s_along), 1e-300)))
    origins, dirs = np.array(origins), np.array(dirs)
    sig_theta = np.array(sig_theta)
    verts = []
    for p0, d0, p1, d1, a in zip(origins[:-1], dirs[:-1], origins[1:], dirs[1:], breaks[1:-1], strict=True):
        M = np.column_stack([d0, -d1])
        if abs(np.linalg.det(M)) < 1e-9:
            verts.append(0.5 * (P[a - 1] + P[a]))
        else:
            s0, _ = np.linalg.solve(M, p1 - p0)
            verts.append(p0 + s0 * d0)
    verts = np.array(verts).reshape(-1, 2)
    e0 = origins[0] + ((P[0] - origins[0]) @ dirs[0]) * dirs[0]
    e1 = origins[-1] + ((P[-1] - origins[-1]) @ dirs[-1]) * dirs[-1]
    cross = dirs[:-1, 0] * dirs[1:, 1] - dirs[:-1, 1] * dirs[1:, 0]
    dot = np.einsum("ij,ij->i", dirs[:-1], dirs[1:])
    theta = np.arctan2(cross, dot)
    theta_std = np.hypot(sig_theta[:-1], sig_theta[1:])
    return Segmentation(
        breaks=breaks,
        points=P,
        origins=origins,
        directions=dirs,
        vertices=verts,
        ends=np.vstack([e0, e1]),
        turning_angles=theta,
        turning_angle_std=theta_std,
        rss=rss,
        rss_by_count=np.array([rss]) if rss_by_count is None else rss_by_count,
    )


def detect_vertices(
    points: np.ndarray,
    n_vertices: int | None = None,
    *,
    max_vertices: int = 40,
    significance: float = 3.0,
) -> Segmentation:
    """Kinks of an ordered 2D polyline.

    Parameters
    ----------
    points : (n, 2) float ndarray
    n_vertices : int, optional
        Known number of kinks (N for an accordion).  When None the count is chosen
        by the Bayesian information criterion over 0..max_vertices kinks, then kinks
        whose turning angle is below ``significance`` standard errors are merged.
    max_vertices : int
    significance : float

    Returns
    -------
    Segmentation
    """
    if n_vertices is not None:
        return segment_polyline(points, n_vertices + 1)
    P = np.asarray(points, dtype=float)
    n = min(P.shape[0], MAX_SEGMENTATION_POINTS)
    kmax = max(1, min(max_vertices + 1, n // 6))
    seg = segment_polyline(P, 1, kmax=kmax, min_fraction=0.5)
    rss = np.maximum(seg.rss_by_count, 1e-300)
    ks = np.arange(1, kmax + 1)
    # Each piece adds a line (2 parameters) and a break (1).
    bic = n * np.log(rss / n) + (3 * ks - 1) * math.log(n)
    bic[~np.isfinite(rss)] = np.inf
    k = int(ks[np.argmin(bic)])
    while k > 1:
        seg = segment_polyline(P, k, min_fraction=0.5)
        weak = np.abs(seg.turning_angles) < significance * seg.turning_angle_std
        if not weak.any():
            return seg
        k -= 1
    return segment_polyline(P, 1)


def kappa_discrete(turning_angles: np.ndarray, N: int, w: float) -> float:
    """Discrete curvature of Eq. 1: kappa = sum(dtheta_i) / ((N+1) w).

    Parameters
    ----------
    turning_angles : (N,) float ndarray, radians
        Signed turning angles at the vertices.
    N : int
        Number of transverse creases (vertices).
    w : float
        Face width, mm (or any length unit; kappa is in its inverse).

    Returns
    -------
    float
        kappa in 1/mm.  For vertices on a circle of radius R_v,
        kappa R_v = (N/(N+1)) (phi/2) / sin(phi/2), phi the turning per kink.
    """
    if N < 1 or not w > 0:
        raise ValueError(f"N must be >= 1 and w > 0, got N={N}, w={w}")
    a = np.asarray(turning_angles, dtype=float)
    return float(np.sum(a)) / ((N + 1) * w)
