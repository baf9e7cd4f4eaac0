"""The central crease of a scanned accordion: the sharp mountain ridge along the sheet.

Two stages:

1. *Trace* on the APSS curvature map.  Ridge candidates are the vertices whose signed
   mean curvature is above half its 99.5th percentile (with the pattern known, and no
   candidate crease crossing the junctions, 0.3 and then 0.2 of it); from a few seeds the ridge is
   followed in steps of half a support, each step re-centred on the weighted centroid of
   the candidates in a slab across the ridge, the direction updated with momentum (so
   that the trace runs straight through the junctions with the transverse creases) and
   gaps up to ``MAX_GAP`` supports jumped (holes).  Both signs are tried (the normals'
   orientation is arbitrary); the longest trace wins (with ``expected_length``: the one
   closest to it).
2. *Refine* without curvature: APSS spreads a fold over ~10 edges and the candidates'
   centroid sits below the apex, so every trace point is replaced by the apex of the raw
   vertices in a thin cross-section (``shared/research/scan-apss.md``: "refine after, e.g.
   intersect plane fits on both sides").  Two estimates: the intersection of two lines
   fitted (one trimming pass) to the whole flanks, and a continuous two-line (hinge) fit
   to the points within ``LOCAL_CORE_SPACINGS`` of the apex (:func:`_kink_search`).  The
   wide fit is the more precise where the flanks are flat out to a support (idealised
   folds), but where the faces bend away from the crease or a transverse crease cuts the
   flank (simulated and real sheets, junctions) it meets off the ridge (by 0.5-1.6 mm on
   simulated states); it is kept only when it agrees with the hinge fit within
   ``WIDE_AGREE`` standard errors.  A cross-section whose flanks bend by less than
   ``MIN_FOLD_DEG`` is not a crease and is dropped.  After the extension past holes and
   ends the whole crease is sectioned again densely, smoothed along itself (a local
   quadratic over ``SMOOTH_SUPPORTS`` supports), its component normal to its SVD plane
   smoothed robustly over ``LATERAL_SUPPORTS`` supports (:func:`_robust_lateral`), and
   carried on straight to the surface's ends (:func:`_to_ends`; the paper's R weighs the
   ends most).

The result is refused (``success=False``) when no ridge, too short a ridge (or, with the
pattern known, one whose length is far from (N+1) w), too gentle a fold, or a rough path
(noise followed instead of a crease) is found.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import partial

import numpy as np

from accordion.plane import fit_plane
from accordion.polyline import arc_length, resample, tls_line

__all__ = ["CreaseTrace", "extract_crease"]

#: Candidates: signed H above this fraction of its 99.5th percentile; with the pattern known
#: (a ``validate`` test), the lower fractions are tried in turn while no candidate validates.
CANDIDATE_FRACTIONS = (0.5, 0.3, 0.2)
#: A ridge's peak H must exceed this multiple of the scan's median |H|.
MIN_PEAK_RATIO = 3.0
#: Largest hole crossed along the trace, in supports.
MAX_GAP = 3.0
#: RANSAC scores within this relative difference are ties (broken by the circle's fit, _arc_trace).
TIE_REL = 1e-9
#: Smallest bend between the two flanks of a crease cross-section, degrees.
MIN_FOLD_DEG = 10.0
#: A flank in a cross-section needs this many points, the ones its line fit keeps spread
#: along the fitted line over this fraction of the scale (near holes and the sheet's ends the slab
#: is cut and the apex gets noisy).
MIN_FLANK_POINTS = 10
MIN_FLANK_EXTENT = 0.4
#: Gaussian width (in supports) of the weight across the predicted path of the trace.
ACROSS_WIDTH = 0.5
#: A candidate crease whose direction changes by more than this between chords one
#: support long has turned onto another crease (the central crease turns by w / R per
#: vertex, a few degrees to a few tens).
MAX_TRACE_TURN_DEG = 45.0
#: The finished crease (smoothed, continued to the ends) may turn by at most this between
#: successive one-support chords.  Measured 2026-12-12 on the creases accepted from scans of
#: simulated states and idealised long-faced accordions: 2-20 deg (the simulated end faces
#: turn by ~25 deg at the last junction, spread over a support); a crease whose head hooked
#: onto the end face of a simulated N=9 l=100 state (points 7.5 mm off, R 7.8% off): 37 deg.
MAX_FINISHED_TURN_DEG = 30.0
#: ... and by at most this between chords one chord apart (a turn over two supports, which
#: a corner in mid-chord cannot split): the true crease of a simulated N=9 l=100 state 30
#: deg at its end faces (scans: 28-31), a head that followed a facet ridge of the end face
#: (its chord turns 22-25 deg each) 50 deg.
MAX_FINISHED_TURN2_DEG = 40.0
#: Cross-sections whose flank fits are worse than this multiple of the median are dropped.
MAX_SECTION_RMS = 2.0
#: Apex of each cross-section from the points within this many point spacings of it (a
#: continuous two-line fit, :func:`_kink_search`) ...
LOCAL_CORE_SPACINGS = 3.0
LOCAL_SLAB_SPACINGS = 3.0
#: ... unless the wide flank fits' apex is within this many standard errors of it, both
#: across the ridge and in height (:func:`_cross_section`).
WIDE_AGREE = 3.0
#: A cross-section with no point within this many spacings (across the ridge) of the wide
#: fits' apex has a hole there and gives no apex.
HOLE_SPACINGS = 1.5
#: Momentum of the trace direction (weight of the previous direction).
MOMENTUM = 0.7
#: Seeds tried per sign (raw traces), and how many of the best raw traces are refined.
N_SEEDS = 40
N_REFINED = 4
#: With a ``validate`` test that none of those passes, at most this many more raw traces are refined.
MAX_EXTRA_REFINED = 6
#: With the pattern known, a crease shorter or longer than (N+1) w by more than this
#: fraction is refused.
MAX_LENGTH_MISMATCH = 0.5
#: A crease is at least this many supports long, or - with (N+1) w known - within this
#: fraction of it and at least MIN_SHORT_SUPPORTS supports long.
MIN_LENGTH_SUPPORTS = 10.0
SHORT_CREASE_MISMATCH = 0.25
MIN_SHORT_SUPPORTS = 4.0
#: The trace and cross-section scale is the median APSS support, but at least this many
#: point spacings (at small filter scales the support holds too few points to follow a ridge).
MIN_SCALE_SPACINGS = 10.0
#: Refined crease points are this many point spacings apart (at least 0.1 support).
DENSE_STEP_SPACINGS = 2.0
#: Crease points further than this many robust deviations (and DESPIKE_MIN_SPACINGS point
#: spacings) from a quadratic through their neighbours are dropped.
DESPIKE_Z = 4.0
DESPIKE_MIN_SPACINGS = 1.0
#: Final smoothing of the crease points: a local quadratic over this many supports either side.
SMOOTH_SUPPORTS = 0.5
#: Robust smoothing of the crease's component normal to its SVD plane: a Tukey-weighted local
#: quadratic over this many supports either side (:func:`_robust_lateral`).
LATERAL_SUPPORTS = 2.0
#: Straight continuation of the crease to the surface's end: at most this many supports.
MAX_END_SUPPORTS = 1.5
END_FIT_SUPPORTS = 0.75
#: A crease whose points lie (median) further than this fraction of the trace scale from a
#: local quadratic through their neighbours is noise, not a crease.
MAX_ROUGHNESS = 0.05
#: A refined crease's end points further than this (in supports) off the line of the crease
#: behind them are dropped before the continuation (:func:`_trim_ends`).
END_OFF_LINE = 0.25


@dataclass(frozen=True)
class CreaseTrace:
    """The extracted central crease.

    Attributes
    ----------
    success : bool
    message : str
    points : (k, 3) float ndarray, mm
        Refined crease points, ordered from one end to the other.
    trace : (j, 3) float ndarray, mm
        The raw trace on the curvature map.
    up : (3,) float ndarray
        Mean direction from the flanks to the ridge (the free edges lie on the other
        side).
    fold_deg : float
        Median bend between the flanks, degrees (positive: a mountain seen from ``up``).
    rms_mm : float
        Median rms residual of the flank line fits, mm.
    sign : int
        Sign of H on the ridge for the given normals.
    warnings : tuple of str
    extrapolated_mm : (2,) tuple of float
        Length of straight continuation added at the first and the last end (no
        cross-section fits there: the sheet's end cuts the flanks).
    scale_mm : float
        The trace and cross-section scale (the median APSS support, at least
        ``MIN_SCALE_SPACINGS`` spacings): the points' errors are correlated over it.
    """

    success: bool
    message: str
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    trace: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    up: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))
    fold_deg: float = math.nan
    rms_mm: float = math.nan
    sign: int = 0
    warnings: tuple = ()
    extrapolated_mm: tuple = (0.0, 0.0)
    scale_mm: float = math.nan

    def __bool__(self) -> bool:
        return bool(self.success)


def _unit(v):
    n = np.linalg.norm(v)
    return v / n if n > 0 else v


def _trace_from(seed, C, W, tree, rho, max_steps):
    """Follow the ridge from a seed in both directions; returns an ordered (k, 3) array."""
    idx = tree.query_ball_point(seed, rho)
    if len(idx) < 5:
        return None
    X, w = C[idx], W[idx]
    p = (w[:, None] * X).sum(0) / w.sum()
    Y = (X - p) * np.sqrt(w)[:, None]
    ev, evec = np.linalg.eigh(Y.T @ Y)
    if ev[2] <= 0 or ev[1] / ev[2] > 0.3:  # not line-like (junction or blob)
        return None
    d0 = evec[:, 2]
    step = 0.5 * rho
    halves = []
    for d in (d0, -d0):
        pts = []
        q, dd = p.copy(), d.copy()
        for _ in range(max_steps):
            found = False
            for k in range(1, int(MAX_GAP / 0.5) + 1):
                g = q + k * step * dd
                ii = tree.query_ball_point(g, rho)
                if ii:
                    Xi = C[ii]
                    along = (Xi - g) @ dd
                    sel = np.abs(along) < 0.5 * step
                    if sel.sum() >= 3:
                        # candidates far across the predicted path (a side crease meeting this
                        # one at a junction) must not pull the centroid off the ridge
                        across = np.linalg.norm((Xi[sel] - g) - np.outer(along[sel], dd), axis=1)
                        wi = W[ii][sel] * np.exp(-((across / (ACROSS_WIDTH * rho)) ** 2))
                        if wi.sum() <= 0:
                            continue
                        qn = (wi[:, None] * Xi[sel]).sum(0) / wi.sum()
                        found = True
                        break
            if not found:
                break
            dn = _unit(qn - q)
            if dn @ dd < 0.5:  # would turn by > 60 deg: stop rather than follow a side crease
                break
            dd = _unit(MOMENTUM * dd + (1 - MOMENTUM) * dn)
            q = qn
            pts.append(q)
            if len(pts) > 3 and np.linalg.norm(q - p) < step and len(pts) * step > 4 * rho:
                break  # closed loop
        halves.append(pts)
    fwd, bwd = halves
    out = np.array(bwd[::-1] + [p] + fwd)
    return out


def _max_turn_deg(pts, step, skip: int = 0):
    """Largest angle between chords of a polyline resampled every ``step``: successive
    chords, or with ``skip`` that many chords between the two compared (a corner in the
    middle of a chord is split between its two neighbours' turns; with ``skip = 1`` it is
    seen whole)."""
    length = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
    n = int(length / step) + 1
    if n < 3:
        return 0.0
    q = resample(pts, n)
    d = np.diff(q, axis=0)
    d /= np.linalg.norm(d, axis=1)[:, None] + 1e-300
    if len(d) < 2 + skip:
        return 0.0
    c = np.clip(np.sum(d[1 + skip:] * d[: len(d) - 1 - skip], axis=1), -1.0, 1.0)
    return float(np.degrees(np.arccos(c)).max())


def _end_tangent(tr, at_end: bool, n: int = 3):
    """Unit direction of a polyline leaving its last (or first) point."""
    seg = tr[-n:] if at_end else tr[:n][::-1]
    return _unit(seg[-1] - seg[0])


def _stitch(traces, rho, max_gap_supports: float = 2.0 * MAX_GAP, max_turn_deg: float = 25.0):
    """Join raw traces that continue one another across junctions and holes.

    Where transverse creases are as sharp as the central one (real accordions, simulated
    states), the curvature at every vertex is a cross and a trace stops there; the central
    crease then comes back as pieces about w long.  Starting from each of the longest
    traces, a chain is extended at either end by the points of any other trace that lie
    ahead of that end (within ``max_gap_supports`` supports, at most ``rho`` off the line
    ahead), provided that trace runs the same way there (turn below ``max_turn_deg``).
    Returns the chains that grew (ordered polylines).
    """
    traces = [np.asarray(t, float) for t in traces if t is not None and len(t) >= 3]
    if len(traces) < 2:
        return []
    cos_max = math.cos(math.radians(max_turn_deg))
    order = sorted(range(len(traces)), key=lambda i: -len(traces[i]))
    out = []
    for start in order[: min(6, len(order))]:
        chain = traces[start].copy()
        used = {start}
        grown = False
        for _ in range(4 * len(traces)):
            best = None
            for at_end in (True, False):
                e = chain[-1] if at_end else chain[0]
                d = _end_tangent(chain, at_end)
                for j, t in enumerate(traces):
                    if j in used:
                        continue
                    rel = t - e
                    ahead = rel @ d
                    lateral = np.linalg.norm(rel - np.outer(ahead, d), axis=1)
                    sel = (ahead > 0) & (lateral < rho)
                    if sel.sum() < 3 or np.ptp(ahead[sel]) < rho:  # a crossing trace grazes the line
                        continue
                    gap = float(ahead[sel].min())
                    if gap > max_gap_supports * rho:
                        continue
                    pts = t[sel][np.argsort(ahead[sel])]
                    if abs(_unit(pts[-1] - pts[0]) @ d) < cos_max:
                        continue
                    if best is None or gap < best[0]:
                        best = (gap, j, at_end, pts)
            if best is None:
                break
            _, j, at_end, pts = best
            used.add(j)
            chain = np.vstack([chain, pts]) if at_end else np.vstack([pts[::-1], chain])
            grown = True
        if grown:
            out.append(chain)
    return out


def _circle3(a, b, c):
    """Centre, unit normal and radius of the circle through three 3D points (None if collinear)."""
    ab, ac = b - a, c - a
    n = np.cross(ab, ac)
    nn = float(n @ n)
    if nn < 1e-12 * float(ab @ ab) * float(ac @ ac):
        return None
    centre = a + (np.cross(n, ab) * float(ac @ ac) + np.cross(ac, n) * float(ab @ ab)) / (2.0 * nn)
    return centre, n / math.sqrt(nn), float(np.linalg.norm(a - centre))


def _arc_trace(C, W, rho, expected_length, rng, n_trials: int = 600):
    """The central crease as the planar circular arc carrying the most ridge weight.

    A model-based alternative to following the ridge (for scans whose transverse creases
    are as sharp as the central one, so that a tracer stops at every vertex): RANSAC over
    circles through three candidate points (Fischler & Bolles 1981), inliers within half
    a support of the circle, score the weight of the longest run of inliers without a gap
    over ``MAX_GAP`` supports whose length does not exceed 1.3 x ``expected_length``
    (a circle through several transverse creases collects short, separated runs).  The
    winning run, binned every half support along the arc (weighted centroids), is the
    trace that the flank-fit refinement then places on the apex.
    """
    if len(C) < 20 or not expected_length:
        return None
    tol = 0.5 * rho
    best = None
    p = W / W.sum()
    for _ in range(n_trials):
        i, j, k = rng.choice(len(C), 3, replace=False, p=p)
        # the three points should span a good part of the expected crease
        if min(np.linalg.norm(C[i] - C[j]), np.linalg.norm(C[j] - C[k]), np.linalg.norm(C[i] - C[k])) < 2 * rho:
            continue
        circ = _circle3(C[i], C[j], C[k])
        if circ is None or circ[2] > 1e3 * expected_length:
            continue
        centre, n, r = circ
        D = C - centre
        h = D @ n
        q = D - np.outer(h, n)
        rad = np.linalg.norm(q, axis=1)
        inl = np.flatnonzero(np.hypot(rad - r, h) < tol)
        if len(inl) < 10:
            continue
        e1 = _unit(q[i])
        e2 = np.cross(n, e1)
        ang = np.arctan2(q[inl] @ e2, q[inl] @ e1)
        order = np.argsort(ang)
        s = ang[order] * r
        gaps = np.flatnonzero(np.diff(s) > MAX_GAP * rho)
        starts = np.r_[0, gaps + 1]
        ends = np.r_[gaps, len(s) - 1]
        wts = W[inl][order]
        dev = np.hypot(rad - r, h)[inl][order]
        for a0, a1 in zip(starts, ends, strict=True):
            length = s[a1] - s[a0]
            if length > 1.3 * expected_length or length < 2 * rho:
                continue
            score = float(wts[a0:a1 + 1].sum())
            if best is not None and score < best[0] * (1.0 - TIE_REL):
                continue
            # several triples can give the same inlier run, with scores equal to rounding:
            # among (near-)ties the circle that fits the run best wins, so that the choice
            # does not hang on the last bits of the curvature map (measured: a 4e-14 change
            # moved one scan's crease from 78.8 to 72.8 mm when the first-found tie won)
            fit = float(np.sum(wts[a0:a1 + 1] * dev[a0:a1 + 1] ** 2) / score)
            if best is None or score > best[0] * (1.0 + TIE_REL) or fit < best[3]:
                best = (score, inl[order[a0:a1 + 1]], s[a0:a1 + 1], fit)
    if best is None:
        return None
    _, idx, s, _ = best
    edges = np.arange(s[0], s[-1] + 0.5 * rho, 0.5 * rho)
    pts = []
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        m = (s >= lo) & (s < hi)
        if m.sum() >= 2:
            w = W[idx[m]]
            pts.append((w[:, None] * C[idx[m]]).sum(0) / w.sum())
    return np.array(pts) if len(pts) >= 3 else None


def _robust_sigma(r):
    r = np.asarray(r, float)
    return float(1.4826 * np.median(np.abs(r - np.median(r))))


def _kink_search(a, b, centre, reach, win, step):
    """Apex of a ridge profile b(a) from the points next to it.

    The continuous two-line model b = b0 + s_r (a - a0)_+ + s_l (a - a0)_- is fitted to
    the points within ``win`` of each trial a0 (every ``step`` within ``reach`` of
    ``centre``) and the trial with the smallest residual wins (no trimming: a misplaced
    hinge would trim the points at the apex and score well), refined between grid points
    by a parabola through the scores.  Near a junction the flanks of a wide cross-section
    are broken by the transverse creases, and the faces of a sheet bend away from the
    crease; a window that straddles the true apex is the only one whose both sides are
    straight.

    Returns (a0, b0, rms, standard error of a0, standard error of b0) or None when no
    trial is a ridge."""
    grid = np.arange(centre - reach, centre + reach + 0.5 * step, step)
    # every trial at once through the 3x3 normal equations (the two hinge columns are
    # disjoint, so their cross term is zero); b is centred for the residual sums
    y = b - b.mean()
    D = a[None, :] - grid[:, None]
    M = np.abs(D) < win
    P = np.where(M, np.maximum(D, 0.0), 0.0)
    Q = np.where(M, np.minimum(D, 0.0), 0.0)
    n = M.sum(1).astype(float)
    n_r = (M & (D > 0)).sum(1)
    n_l = (M & (D < 0)).sum(1)
    Sp, Sq = P.sum(1), Q.sum(1)
    G = np.zeros((len(grid), 3, 3))
    G[:, 0, 0], G[:, 0, 1], G[:, 0, 2] = n, Sp, Sq
    G[:, 1, 0], G[:, 1, 1] = Sp, (P * P).sum(1)
    G[:, 2, 0], G[:, 2, 2] = Sq, (Q * Q).sum(1)
    rhs = np.stack([M @ y, P @ y, Q @ y], axis=1)
    usable = (n_r >= 4) & (n_l >= 4)
    G[~usable] = np.eye(3)
    coefs = np.linalg.solve(G, rhs[:, :, None])[:, :, 0]
    rss = np.maximum(M @ (y * y) - np.sum(coefs * rhs, axis=1), 0.0)
    ridge = usable & (coefs[:, 1] < 0) & (coefs[:, 2] > 0)
    scores = np.where(ridge, rss / np.maximum(n - 3, 1), np.inf)
    if not np.isfinite(scores).any():
        return None
    i = int(np.argmin(scores))
    a0 = float(grid[i])
    if 0 < i < len(grid) - 1 and np.isfinite(scores[i - 1]) and np.isfinite(scores[i + 1]):
        den = scores[i - 1] - 2 * scores[i] + scores[i + 1]
        if den > 0:
            a0 += 0.5 * step * float(np.clip((scores[i - 1] - scores[i + 1]) / den, -1.0, 1.0))
    coef = coefs[i]
    b0 = float(coef[0] + b.mean() + (coef[1] if a0 > grid[i] else coef[2]) * (a0 - grid[i]))
    rms = math.sqrt(scores[i])
    se = 2.0 * rms * math.sqrt(1.0 / max(n_r[i], 1) + 1.0 / max(n_l[i], 1)) / float(coef[2] - coef[1])
    # the height's standard error: the hinge model's intercept at a0 over the window's points
    d = a - a0
    m = np.abs(d) < win
    X = np.column_stack([np.ones(int(m.sum())), np.maximum(d[m], 0.0), np.minimum(d[m], 0.0)])
    se_b = rms * math.sqrt(max(float(np.linalg.pinv(X.T @ X)[0, 0]), 0.0))
    return a0, b0, rms, se, se_b


def _cross_section(P_all, tree_all, p, t, up, rho, spacing):
    """Apex of the fold at p in the slab across tangent t: the hinge fit next to the apex
    (:func:`_kink_search`), or the intersection of line fits to the whole flanks where the
    two agree (across the ridge and in height).  Returns (apex or None, bend in degrees,
    rms of the flank line fits, rms of the hinge fit)."""
    slab = max(1.5 * spacing, 0.05 * rho)
    a_in = 2.0 * spacing
    up = _unit(up - (up @ t) * t)
    e1 = np.cross(t, up)
    ii = tree_all.query_ball_point(p, 1.5 * rho)
    if len(ii) < 20:
        return None, math.nan, math.nan, math.nan
    X0 = P_all[ii] - p
    along = X0 @ t
    if (along > 0.5 * slab).sum() < 3 or (along < -0.5 * slab).sum() < 3:
        return None, math.nan, math.nan, math.nan  # the sheet's end (or a hole) cuts the slab
    X = X0[np.abs(along) < slab]
    a, b = X @ e1, X @ up
    lines = []
    for side in (1, -1):
        m = side * a > a_in
        if m.sum() < MIN_FLANK_POINTS:
            return None, math.nan, math.nan, math.nan
        A = np.column_stack([a[m], np.ones(m.sum())])
        y = b[m]
        coef = np.linalg.lstsq(A, y, rcond=None)[0]
        r = y - A @ coef
        mad = 1.4826 * np.median(np.abs(r - np.median(r))) + 1e-12
        keep = np.abs(r) < 3 * mad + 1e-9
        if keep.sum() >= 6:
            coef = np.linalg.lstsq(A[keep], y[keep], rcond=None)[0]
            r = y[keep] - A[keep] @ coef
        else:
            keep = np.ones(m.sum(), bool)
        # the flank's extent along its fitted line, over the points the fit kept: across the
        # fold a flank 65 deg below the plane normal to `up` spans only cos 65 = 0.42 of its
        # length (the sections of sharp folds failed), and the distances from the section's
        # centre, used before, counted points off the flank (one outlier spike); a second
        # layer with more points than the flank still pulls the fit: docs/scan_accuracy.md,
        # "Sharp central folds"
        if np.ptp(A[keep, 0]) * math.hypot(1.0, coef[0]) < MIN_FLANK_EXTENT * rho:
            return None, math.nan, math.nan, math.nan
        lines.append((coef, float(np.sqrt(np.mean(r * r)))))
    (mr, cr), rr = lines[0]
    (ml, cl), rl = lines[1]
    ur = _unit(np.array([1.0, mr]))
    ul = _unit(np.array([-1.0, -ml]))
    bend = math.degrees(math.pi - math.acos(float(np.clip(ur @ ul, -1, 1))))
    if mr > ml:  # b(a) convex: a valley seen from `up`
        bend = -bend
    rms = 0.5 * (rr + rl)
    if abs(mr - ml) < 1e-9:
        return None, bend, rms, math.nan
    a_star = (cl - cr) / (mr - ml)
    if abs(a_star) > 0.5 * rho:
        return None, bend, rms, math.nan
    b_star = mr * a_star + cr
    # the apex from the points next to it, in a thicker slab (the crease is straight over
    # a few spacings along itself; the two-line fit needs the points)
    thick = max(slab, LOCAL_SLAB_SPACINGS * spacing)
    Xk = X0[np.abs(along) < thick]
    if along.max() < 0.8 * thick or along.min() > -0.8 * thick:
        Xk = X  # cut by the sheet's end: the thin slab only
    ak = Xk @ e1
    if not np.any(np.abs(ak - a_star) <= HOLE_SPACINGS * spacing):
        # a hole at the apex: the hinge fit finds a false apex on the hole's rim (a hole on
        # the crease of a simulated N=7 l=25 w=10 scan: a run of apexes up to 2.7 mm off,
        # smooth enough to pass the despiking) - no apex here; the crease is bridged from
        # the sections either side
        return None, bend, rms, math.nan
    kink = _kink_search(ak, Xk @ up, a_star, 0.5 * rho, LOCAL_CORE_SPACINGS * spacing, 0.5 * spacing)
    if kink is None:
        return p + a_star * e1 + b_star * up, bend, rms, math.nan
    a_k, b_k, local_rms, se, se_b = kink
    if abs(a_star - a_k) < WIDE_AGREE * se and abs(b_star - b_k) < WIDE_AGREE * se_b:
        # the wide fits agree with the points next to the apex: the flanks are straight
        # across the whole cross-section (idealised folds, flat faces) and the wide fits,
        # using the most points, are the more precise.  Both coordinates: on a symmetric
        # fold whose faces flatten away from the crease the wide lines meet below the apex
        # at the right a (simulated N=7 l=50 w=12, regime II: ~1 mm low mid-face; tested
        # on a alone, noise 0.1 mm made se wide enough to pass and R read 2.5% off)
        return p + a_star * e1 + b_star * up, bend, rms, local_rms
    return p + a_k * e1 + b_k * up, bend, rms, local_rms


def _refine(P_all, tree_all, trace, up_of, rho, spacing):
    """Cross-section refinement of every trace point.

    Returns (points, bends, rms of the wide flank fits, rms of the local two-line fit)."""
    n = len(trace)
    out = np.full((n, 3), np.nan)
    bends = np.full(n, np.nan)
    rms = np.full(n, np.nan)
    local = np.full(n, np.nan)
    for i in range(n):
        t = _unit(trace[min(i + 2, n - 1)] - trace[max(i - 2, 0)])
        apex, bends[i], rms[i], local[i] = _cross_section(P_all, tree_all, trace[i], t, up_of(trace[i]),
                                                          rho, spacing)
        if apex is not None:
            out[i] = apex
    return out, bends, rms, local


def _quadratic_at(s, pts, j, s0):
    """Value at arc length s0 of the least-squares quadratic (in arc length s) through pts[j]."""
    A = np.column_stack([np.ones(len(j)), s[j] - s0, (s[j] - s0) ** 2])
    return np.linalg.lstsq(A, pts[j], rcond=None)[0][0]


def _local_residuals(pts, half=5):
    """Distance of each point from a quadratic (in arc length) through its 2 * half neighbours."""
    n = len(pts)
    if n < 2 * half + 2:
        return np.zeros(n)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    res = np.zeros(n)
    for i in range(n):
        lo, hi = max(0, i - half), min(n, i + half + 1)
        if hi - lo < 2 * half + 1:  # ends: a one-sided window of the same size
            lo, hi = (0, 2 * half + 1) if lo == 0 else (n - 2 * half - 1, n)
        j = np.array([k for k in range(lo, hi) if k != i])
        res[i] = np.linalg.norm(pts[i] - _quadratic_at(s, pts, j, s[i]))
    return res


def _smooth_along(pts, half_width):
    """Each point replaced by a local quadratic (in arc length) through the points within
    ``half_width`` of it along the crease: the cross-sections' noise is independent from
    one to the next while the crease is smooth on that scale except at its vertices (a
    kink of angle phi is rounded by ~0.1 phi x the window)."""
    n = len(pts)
    if half_width <= 0 or n < 5:
        return pts
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    out = pts.copy()
    for i in range(n):
        j = np.flatnonzero(np.abs(s - s[i]) <= half_width)
        if len(j) >= 4:
            out[i] = _quadratic_at(s, pts, j, s[i])
    return out


def _robust_lateral(pts, half_width, c=4.685, iterations=5):
    """Smooth the crease's coordinate normal to its SVD plane robustly along the crease.

    The central crease of an accordion is nearly planar (a simulated state, N=5 l=30
    w=14.3 Psi0=120: 0.06 mm RMS out of its plane), while the cross-sections next to a
    junction put the apex sideways by up to 0.5 mm over 2-3 mm of crease (measured on
    scans of that state; not at holes, and not seen on the idealised folds).  Each point's
    out-of-plane coordinate is replaced by a local quadratic in arc length over
    ``half_width`` either side, fitted with Tukey's biweight (c = 4.685 MADs; iteratively
    reweighted least squares), which leaves such short excursions out and follows the
    slow out-of-plane drift of a real crease.  Measured (``benchmarks/scan_crease.py``,
    half width 2 supports) on scans of two simulated states: 95th percentile 0.26 -> 0.15
    and 0.29 -> 0.27 mm, worst point 0.71 -> 0.44 and 0.75 -> 0.53 mm; idealised folds,
    worst 0.41 -> 0.29 mm (docs/scan_accuracy.md).
    """
    n = len(pts)
    if n < 8 or half_width <= 0:
        return pts
    pl = fit_plane(pts)
    o = (pts - pl.centroid) @ pl.normal
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    new = o.copy()
    for i in range(n):
        j = np.flatnonzero(np.abs(s - s[i]) <= half_width)
        if len(j) < 6:
            continue
        x = s[j] - s[i]
        A = np.column_stack([np.ones_like(x), x, x * x])
        wt = np.ones(len(j))
        for _ in range(iterations):
            sw = np.sqrt(wt)
            coef = np.linalg.lstsq(A * sw[:, None], o[j] * sw, rcond=None)[0]
            r = o[j] - A @ coef
            scale = 1.4826 * float(np.median(np.abs(r)))
            if not scale > 0:
                break
            u = r / (c * scale)
            wt = np.where(np.abs(u) < 1.0, (1.0 - u * u) ** 2, 0.0)
            if wt.sum() < 3:
                break
        new[i] = coef[0]
    return pts + (new - o)[:, None] * pl.normal


def _despike(pts, spacing, passes=2):
    """Drop crease points far from a quadratic through their neighbours."""
    for _ in range(passes):
        res = _local_residuals(pts)
        if not res.any():
            return pts
        mad = 1.4826 * np.median(np.abs(res - np.median(res)))
        bad = res > max(np.median(res) + DESPIKE_Z * mad, DESPIKE_MIN_SPACINGS * spacing)
        if not bad.any():
            return pts
        pts = pts[~bad]
    return pts


def _resample_step(pts, step):
    """An ordered polyline resampled at about ``step`` (mm) in arc length, ends kept."""
    length = float(arc_length(pts)[-1])
    return resample(pts, max(2, int(math.ceil(length / step)) + 1))


def _trim_ends(pts, rho):
    """Drop the end points of a refined crease that lie off the line of the crease behind
    them (more than ``END_OFF_LINE`` supports).

    A cross-section through a junction can place its apex on the transverse crease, mm
    off the central one (simulated N = 9, l = 100 mm: the last two kept points 5-7 mm off,
    the continuation then setting out along the transverse crease).  The reference is the
    line fitted to the points between a half and two supports from the end: the crease is
    straight within a face."""
    for _ in range(2):
        if len(pts) < 8:
            return pts
        s = arc_length(pts)
        keep = np.ones(len(pts), bool)
        for u in (s, s[-1] - s):
            ref = (u >= 0.5 * rho) & (u <= 2.0 * rho)
            if ref.sum() < 4:
                continue
            c, t, _ = tls_line(pts[ref])
            head = np.flatnonzero(u < 0.5 * rho)
            v = pts[head] - c
            off = np.linalg.norm(v - np.outer(v @ t, t), axis=1)
            bad = head[off > END_OFF_LINE * rho]
            if bad.size:
                keep[u <= u[bad].max()] = False
        if keep.all():
            return pts
        pts = pts[keep]
    return pts


def _extend(P_all, tree_all, pts, up_of, rho, spacing, max_steps, step):
    """Continue a refined crease past its ends (boundaries, holes, junctions) with
    cross-sections of the raw vertices only; returns the points added before the first
    and after the last.

    From each end, cross-sections are tried every ``step`` along the current direction
    (up to ``MAX_GAP`` supports ahead); an apex is taken when it folds by
    ``MIN_FOLD_DEG``, lies within a support of the point tried and within 37 deg of the
    direction as seen from the last apex (simulated end faces turn by ~25 deg at the last
    junction, so the apex beyond a failed section is off the straight line); the
    direction then follows the apexes with ``MOMENTUM``."""
    added = []
    s = arc_length(pts)
    for at_end in (True, False):
        end, u = (pts[-1], s[-1] - s) if at_end else (pts[0], s)
        # the direction of the last support of the crease (a line fit: the refined points
        # are a dense section step apart, and the direction between two of them strayed by
        # 30 deg under their scatter)
        near = pts[u <= rho] if (u <= rho).sum() >= 2 else pts
        # oriented towards this end: the near points ordered so that it comes last
        _, d, _ = tls_line(near if at_end else near[::-1])
        q = end.copy()
        new = []
        for _ in range(max_steps):
            got = None
            for k in range(1, int(MAX_GAP * rho / step) + 1):
                g = q + k * step * d
                apex, bend, _, _ = _cross_section(P_all, tree_all, g, d, up_of(g), rho, spacing)
                if (apex is not None and bend >= MIN_FOLD_DEG and np.linalg.norm(apex - g) < rho
                        and _unit(apex - q) @ d >= 0.8):
                    got = apex
                    break
            if got is None:
                break
            dn = _unit(got - q)
            if dn @ d < 0.8:
                break
            d = _unit(MOMENTUM * d + (1 - MOMENTUM) * dn)
            q = got
            new.append(q)
        added.append(new)
    after, before = added
    return before[::-1], after


def _to_ends(P_all, tree_all, pts, rho, spacing, step):
    """Carry the crease on from each end to where the surface ends.

    The last cross-section sits a slab or more inside the sheet (a cut flank is no fit),
    and the paper's R weighs the ends most: a crease a few mm short reads a percent off.
    The continuation is the straight line of the last ``END_FIT_SUPPORTS`` supports (the
    end faces are flat; an arc of radius R strays from its tangent by s^2 / 2R, 0.02 mm for
    1.5 mm at R = 60 mm); the surface is followed along it through the vertices within a
    spacing, without a gap of more than three spacings,
    at most ``MAX_END_SUPPORTS`` supports.  Returns the points added before the first and
    after the last, and the two lengths added (mm)."""
    from scipy.spatial import cKDTree

    r_cyl, gap_max = 1.0 * spacing, 3.0 * spacing
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    reach = MAX_END_SUPPORTS * rho
    added, lengths = [], []
    for at_end in (False, True):
        u = (s - s[-1]) if at_end else (s[0] - s)  # arc length outward from this end, <= 0
        near = u >= -END_FIT_SUPPORTS * rho
        none = (np.zeros((0, 3)), 0.0)
        if near.sum() < 4:
            added.append(none[0])
            lengths.append(none[1])
            continue
        A = np.column_stack([np.ones(near.sum()), u[near]])
        coef = np.vstack([np.linalg.lstsq(A, pts[near], rcond=None)[0], np.zeros(3)])
        ds = 0.25 * spacing
        uu = np.arange(ds, reach + ds, ds)
        if len(uu) < 2:
            added.append(none[0])
            lengths.append(none[1])
            continue
        curve = coef[0] + np.outer(uu, coef[1]) + np.outer(uu * uu, coef[2])
        ii = tree_all.query_ball_point(0.5 * (curve[0] + curve[-1]), 0.5 * reach + r_cyl + reach * 0.1)
        lat, j = cKDTree(curve).query(P_all[ii])
        inside = (lat < r_cyl) & (j < len(uu) - 1)  # beyond the last sample: no information
        t = np.sort(uu[j[inside]])
        stop = np.flatnonzero(np.diff(np.r_[0.0, t]) > gap_max)
        t = t[: stop[0]] if stop.size else t
        t_end = float(t[-1]) if len(t) else 0.0
        if t_end < 0.5 * step:
            added.append(none[0])
            lengths.append(none[1])
            continue
        k = np.arange(1, int(t_end / step) + 1) * step
        if t_end - (k[-1] if len(k) else 0.0) > 0.25 * step:
            k = np.r_[k, t_end]
        new = coef[0] + np.outer(k, coef[1]) + np.outer(k * k, coef[2])
        added.append(new if at_end else new[::-1])
        lengths.append(t_end)
    return added[0], added[1], lengths


def extract_crease(
    vertices: np.ndarray,
    H: np.ndarray,
    normals: np.ndarray,
    support: np.ndarray,
    *,
    trusted: np.ndarray | None = None,
    expected_length: float | None = None,
    validate=None,
) -> CreaseTrace:
    """Find the central crease of an accordion scan as an ordered 3D polyline.

    Parameters
    ----------
    vertices : (n, 3) float ndarray, mm
        Cleaned scan vertices.
    H : (n,) float ndarray, 1/mm
        APSS mean curvature (NaN allowed).
    normals : (n, 3) float ndarray
        Normals that H's sign refers to.
    support : (n,) float ndarray, mm
        APSS support radius per vertex.
    trusted : (n,) bool ndarray, optional
        Vertices whose curvature is not biased by a boundary (:func:`scan.trust.trusted_mask`);
        only they seed and carry the trace (APSS overshoots along free edges, which would
        otherwise look like long ridges).  Default: every vertex with a curvature.
    expected_length : float, optional
        (N + 1) w when the pattern is known, mm.
    validate : callable, optional
        ``validate(trace) -> bool`` on a finished crease: whether it is the central crease
        (e.g. its junctions show the transverse folds, :func:`scan.regime.measure_regime`).
        Candidates are then taken in order of score until one validates, refining further
        raw traces when none of the first ones does (long faces: a transverse crease is
        longer than the central one, and a stretch of it can match (N+1) w better), then
        with the lower candidate thresholds of ``CANDIDATE_FRACTIONS`` (transverse folds
        sharper than the central crease leave it below half the peak).  When none
        validates, the best candidate at the first threshold is returned, as without
        ``validate``.

    Returns
    -------
    CreaseTrace
        Falsy, with a message, when no trustworthy crease is found.
    """
    from scipy.spatial import cKDTree

    P = np.asarray(vertices, float)
    H = np.asarray(H, float)
    Nrm = np.asarray(normals, float)
    valid = np.isfinite(H)
    if trusted is not None:
        valid &= np.asarray(trusted, bool)
    if valid.sum() < 50:
        return CreaseTrace(False, "too few vertices with a curvature")
    tree_all = cKDTree(P)
    dnn, _ = tree_all.query(P[:: max(1, len(P) // 20000)], k=2)
    spacing = float(np.median(dnn[:, 1]))
    rho = max(float(np.median(np.asarray(support)[valid])), MIN_SCALE_SPACINGS * spacing)
    med_abs = float(np.median(np.abs(H[valid])))
    max_steps = int(4 * (np.ptp(P, axis=0).max() / (0.5 * rho))) + 10
    step_dense = max(DENSE_STEP_SPACINGS * spacing, 0.1 * rho)
    S = _Surface(P, H, Nrm, valid, tree_all, spacing, rho, med_abs, max_steps, step_dense, expected_length)
    first, ok = _attempt(S, CANDIDATE_FRACTIONS[0], validate)
    if validate is None or ok:
        return first
    # the pattern is known and the strongest ridges are not the central crease (long faces:
    # transverse folds sharper than the central one leave it below the candidate threshold)
    for fraction in CANDIDATE_FRACTIONS[1:]:
        ct, ok = _attempt(S, fraction, validate)
        if ok:
            return ct
    return first


@dataclass(frozen=True)
class _Surface:
    """The scan as :func:`extract_crease`'s steps see it (mm): vertices ``P``, APSS mean
    curvature ``H`` and ``normals``, the vertices that may carry a ridge (``valid``), their
    KD-tree, point spacing, trace scale ``rho``, median |H|, step budget, the dense
    section step and (N+1) w when known."""

    P: np.ndarray
    H: np.ndarray
    normals: np.ndarray
    valid: np.ndarray
    tree: object
    spacing: float
    rho: float
    med_abs: float
    max_steps: int
    step_dense: float
    expected_length: float | None

    def score(self, length: float) -> float:
        """Higher is better: closeness to (N+1) w when known, else the length."""
        return -abs(length - self.expected_length) if self.expected_length else length

    def raw_score(self, length: float) -> float:
        """:meth:`score` of a raw trace, which runs on trusted vertices only: those lie a
        support or more inside the sheet's ends (:func:`scan.trust.trusted_mask`), so a
        central crease traced end to end shows (N+1) w - 2 supports (long faces: transverse
        creases' stretches of about (N+1) w ranked above it before, measured on N=5 l=70
        w=10 scans: the central crease's 41-42 mm traces came 13th-15th of 16, after 59-60 mm
        stretches of transverse creases; (N+1) w - 2 supports = 47 mm there)."""
        if not self.expected_length:
            return length
        return -abs(length - max(self.expected_length - 2.0 * self.rho, MIN_SHORT_SUPPORTS * self.rho))


def _up_of(S: _Surface, sign: int, p: np.ndarray) -> np.ndarray:
    """The bisector of the fold at p: mean normal of the surface within half a support (both
    flanks); from all vertices, so that it holds near the sheet's ends too, where no trusted
    ridge candidates are left."""
    j = S.tree.query_ball_point(p, 0.5 * S.rho)
    if len(j) < 3:
        _, j = S.tree.query(p, k=8)
    v = sign * S.normals[np.atleast_1d(j)]
    v = v[np.all(np.isfinite(v), axis=1)]
    return _unit(v.sum(0)) if len(v) else np.full(3, np.nan)


def _raw_traces(S: _Surface, sign: int, fraction: float) -> list:
    """[(score, trace)] on the ridge candidates of one sign of H above ``fraction`` of its
    peak, best first (empty when the peak is not sharp or the candidates too few)."""
    sH = sign * S.H
    peak = float(np.percentile(sH[S.valid], 99.5))
    if not peak > MIN_PEAK_RATIO * S.med_abs:
        return []
    cand = S.valid & (sH > fraction * peak)
    if cand.sum() < 20:
        return []
    from scipy.spatial import cKDTree

    ci = np.flatnonzero(cand)
    C, W = S.P[ci], sH[ci] - fraction * peak
    tree = cKDTree(C)
    # seeds spread over the candidates (farthest-point sampling from the strongest);
    # cheap raw traces from all of them, refinement only for the most promising
    seeds = [int(np.argmax(W))]
    dmin = np.linalg.norm(C - C[seeds[0]], axis=1)
    while len(seeds) < N_SEEDS and dmin.max() > 2 * S.rho:
        seeds.append(int(np.argmax(dmin)))
        dmin = np.minimum(dmin, np.linalg.norm(C - C[seeds[-1]], axis=1))
    raw = []
    for j in seeds:
        tr = _trace_from(C[j], C, W, tree, S.rho, S.max_steps)
        if tr is None or len(tr) < 3:
            continue
        raw.append((S.raw_score(float(np.linalg.norm(np.diff(tr, axis=0), axis=1).sum())), tr))
    arc = _arc_trace(C, W, S.rho, S.expected_length, np.random.default_rng(0))
    if arc is not None:
        raw.append((S.raw_score(float(np.linalg.norm(np.diff(arc, axis=0), axis=1).sum())), arc))
    for tr in _stitch([t for _, t in raw], S.rho):
        raw.append((S.raw_score(float(np.linalg.norm(np.diff(tr, axis=0), axis=1).sum())), tr))
    raw.sort(key=lambda x: -x[0])
    return raw


def _sections(S: _Surface, tr: np.ndarray, up_of):
    """Cross-sections on a dense resampling of a trace (vertices need several per face):
    (trace, points, bends, rms, ok)."""
    n_dense = max(len(tr), int(np.linalg.norm(np.diff(tr, axis=0), axis=1).sum() / S.step_dense) + 1)
    tr = resample(tr, n_dense)
    pts, bends, rms, _ = _refine(S.P, S.tree, tr, up_of, S.rho, S.spacing)
    ok = np.all(np.isfinite(pts), axis=1) & (bends >= MIN_FOLD_DEG)
    if ok.sum() >= 10:
        # a cross-section through a junction fits a second fold with a line: its
        # flanks fit badly and its apex is pulled off the crease
        ok &= rms <= MAX_SECTION_RMS * float(np.nanmedian(rms[ok]))
    return tr, pts, bends, rms, ok


# a run of failed re-sections is bridged when the successes either side of it lie at most
# MAX_BRIDGED_GAP supports apart and END_KEEP supports or more from either end, and at least
# half of its sections found an apex (_drop_bridged)
MAX_BRIDGED_GAP = 1.5
END_KEEP = 1.0


def _drop_bridged(tr, pts, ok, rho):
    """The re-sectioned crease: the apexes where a section succeeded, the trace's points
    where it failed - except runs of failures to bridge, which are dropped.

    A run is bridged (its neighbours' chord stands in for it after the even resampling)
    when the successful sections either side of it are at most ``MAX_BRIDGED_GAP`` supports
    apart along the trace, there are two successes within half a support on either side,
    those either side lie ``END_KEEP`` supports or more from both ends, and at least half its
    sections found an apex that then failed the bend or flank-fit test.  Nothing here knows
    where the junctions are, but that is where such runs come from: the sections 1-3 mm
    before a junction fit its second fold (``_sections``' rms test), and the
    continued trace they would keep can run 0.6 mm off the crease there (held-out simulated
    state 13, scan 0, before its first junction: the crease 0.37 -> 0.24 mm off).  Runs
    without apexes (a hole on the crease) keep the trace's points: a chord across a hole
    biased R on a strongly curved crease (held-out idealised seed 47, N=3 R=19.8 mm: +1.17 ->
    +2.12%).  So do the ends, where the continuation onto an end face is all there is
    (docs/scan_accuracy.md, "Failed sections at the junctions").  (A trace that was not
    continued is not sectioned again: its failed sections, holes included, are simply left
    out, ``_refine_trace``.)  The later despiking may still remove a success beside a bridged
    run, so the chord can end up longer than ``MAX_BRIDGED_GAP`` supports.

    Parameters
    ----------
    tr, pts : (n, 3) float ndarray, mm
        The trace's points and the apexes found there (NaN rows where none was).
    ok : (n,) bool ndarray
        The sections that passed.
    rho : float, mm
        Support.

    Returns
    -------
    (m, 3) float ndarray, m <= n, in the trace's order.
    """
    out = np.where(ok[:, None], pts, tr)
    s = arc_length(tr)
    found = np.all(np.isfinite(pts), axis=1)
    keep = np.ones(len(tr), bool)
    n = len(tr)
    i = 0
    while i < n:
        if ok[i]:
            i += 1
            continue
        j = i
        while j < n and not ok[j]:
            j += 1
        if (i > 0 and j < n and s[j] - s[i - 1] <= MAX_BRIDGED_GAP * rho
                and s[i - 1] >= END_KEEP * rho and s[-1] - s[j] >= END_KEEP * rho
                and 2 * found[i:j].sum() >= j - i):
            left = ok & (s >= s[i - 1] - 0.5 * rho) & (s <= s[i - 1])
            right = ok & (s <= s[j] + 0.5 * rho) & (s >= s[j])
            if left.sum() >= 2 and right.sum() >= 2:
                keep[i:j] = False
        i = j
    return out[keep]


def _refine_trace(S: _Surface, tr: np.ndarray, sign: int, failures: list):
    """A raw trace -> (score, sign, trace, points, length, bends, rms, ok), or None (too
    few folded cross-sections: their median bend goes to ``failures``; or it turned onto a
    transverse crease)."""
    up_of = partial(_up_of, S, sign)
    tr, pts, bends, rms, ok = _sections(S, tr, up_of)
    if ok.sum() < 3:
        failures.append(float(np.nanmedian(bends)) if np.any(np.isfinite(bends)) else math.nan)
        return None
    kept = _despike(_trim_ends(pts[ok], S.rho), S.spacing)
    if len(kept) < 3:
        return None
    before, after = _extend(S.P, S.tree, kept, up_of, S.rho, S.spacing, S.max_steps, 0.5 * S.rho)
    # the continuation's apexes are half a support apart, on straight end faces: resampled
    # as densely as the sections, so that the smoothing and _to_ends see as many points there
    parts = [kept]
    if len(before):
        parts.insert(0, _resample_step(np.vstack([before, kept[:1]]), S.step_dense)[:-1])
    if len(after):
        parts.append(_resample_step(np.vstack([kept[-1:], after]), S.step_dense)[1:])
    full = np.vstack(parts)
    if len(parts) > 1:
        # section the continued crease again as densely as the trace, along its own
        # tangents; where a section fails (junctions, the sheet's ends) the continuation's
        # point stays (dropping the failures took the end faces off again: simulated N=9
        # l=100 scans, which turn by 25 deg at their last junctions) - but short runs of
        # sections that found an apex and failed (typically beside a junction) are bridged
        # (_drop_bridged)
        tr2, pts2, bends2, rms2, ok2 = _sections(S, full, up_of)
        full = _despike(_drop_bridged(tr2, pts2, ok2, S.rho), S.spacing)
        tr, bends, rms, ok = tr2, bends2, rms2, ok2
    length = float(np.linalg.norm(np.diff(full, axis=0), axis=1).sum())
    if _max_turn_deg(full, S.rho) > MAX_TRACE_TURN_DEG:
        return None  # turned onto a transverse crease: not the central one
    return (S.score(length), sign, tr, full, length, bends, rms, ok)


def _finish(S: _Surface, cand) -> CreaseTrace:
    """The checks on a refined candidate and, if it passes, its smoothing and continuation
    to the surface's ends."""
    _, sign, tr, pts, length, bends, rms, ok = cand
    rho, expected_length = S.rho, S.expected_length
    fold = float(np.nanmedian(bends[ok]))
    # a ridge shorter than MIN_LENGTH_SUPPORTS supports is not taken for a crease running the
    # sheet's length - unless the pattern is known and the ridge is as long as its central
    # crease: short accordions ((N+1) w = 60 mm against a 6.5 mm support at filter scale 10)
    min_length = MIN_LENGTH_SUPPORTS * rho
    if expected_length:
        min_length = max(min(min_length, (1.0 - SHORT_CREASE_MISMATCH) * expected_length),
                         MIN_SHORT_SUPPORTS * rho)
    if length < min_length:
        return CreaseTrace(False, f"the longest crease found is only {length:.3g} mm long "
                                  f"({length / rho:.2g} supports)", trace=tr, fold_deg=fold, sign=sign)
    if len(pts) < 10:
        return CreaseTrace(False, f"only {len(pts)} crease cross-sections could be fitted", trace=tr,
                           fold_deg=fold, sign=sign)
    if expected_length and abs(length - expected_length) > MAX_LENGTH_MISMATCH * expected_length:
        return CreaseTrace(False, f"the best crease found is {length:.1f} mm long, but (N+1) w = "
                                  f"{expected_length:.1f} mm", trace=tr, fold_deg=fold, sign=sign)
    rough = float(np.median(_local_residuals(pts)))
    if rough > MAX_ROUGHNESS * rho:
        return CreaseTrace(False, f"the crease found is not a smooth curve (points {rough:.2g} mm off "
                                  f"their local fit, > {MAX_ROUGHNESS:g} x the {rho:.2g} mm scale)",
                           trace=tr, fold_deg=fold, sign=sign)
    pts = _smooth_along(pts, SMOOTH_SUPPORTS * rho)
    # before the continuation to the ends, which then follows the corrected tangents
    # (measured: after it, 4/8 instead of 5/8 N=5 state scans within 0.3 mm, worst N=7 0.72 mm)
    pts = _robust_lateral(pts, LATERAL_SUPPORTS * rho)
    head, tail, ends_mm = _to_ends(S.P, S.tree, pts, rho, S.spacing, S.step_dense)
    pts = np.vstack([head, pts, tail])
    turn = _max_turn_deg(pts, rho)
    turn2 = _max_turn_deg(pts, rho, skip=1)
    if turn2 > MAX_FINISHED_TURN2_DEG:
        return CreaseTrace(False, f"the crease found turns by {turn2:.0f} deg within two supports (more than "
                                  f"{MAX_FINISHED_TURN2_DEG:g}): it strays onto another ridge", trace=tr,
                           fold_deg=fold, sign=sign)
    if turn > MAX_FINISHED_TURN_DEG:
        return CreaseTrace(False, f"the crease found turns by {turn:.0f} deg within one support (more than "
                                  f"{MAX_FINISHED_TURN_DEG:g}): it strays onto another ridge", trace=tr,
                           fold_deg=fold, sign=sign)
    warnings = []
    if max(ends_mm) > rho:
        warnings.append(f"the crease was continued straight to the surface's ends by {ends_mm[0]:.1f} and "
                        f"{ends_mm[1]:.1f} mm (no cross-section fitted there)")
    if ok.mean() < 0.8:
        warnings.append(f"{(~ok).sum()} of {len(ok)} crease cross-sections were dropped (holes, junctions)")
    if expected_length and abs(length - expected_length) > 0.25 * expected_length:
        warnings.append(f"crease length {length:.1f} mm differs from (N+1) w = {expected_length:.1f} mm")
    up = _unit(np.mean([_up_of(S, sign, p) for p in pts], axis=0))
    return CreaseTrace(True, "ok", pts, tr, up, fold, float(np.nanmedian(rms[ok])), sign, tuple(warnings),
                       tuple(ends_mm), rho)


def _crossings(tr: np.ndarray, others: list, rho: float) -> int:
    """How many places along the trace ``tr`` other traces cross it: closest approach within
    half a support at more than 45 degrees, places at least a support apart along ``tr``."""
    from scipy.spatial import cKDTree

    if len(tr) < 2:
        return 0
    tree = cKDTree(tr)
    tan = np.gradient(tr, axis=0)
    tan /= np.linalg.norm(tan, axis=1, keepdims=True) + 1e-300
    s = arc_length(tr)
    at = []
    for u in others:
        if u is tr or len(u) < 2:
            continue
        d, j = tree.query(u)
        k = int(np.argmin(d))
        if d[k] > 0.5 * rho:
            continue
        du = _unit(u[min(k + 1, len(u) - 1)] - u[max(k - 1, 0)])
        if abs(float(du @ tan[j[k]])) < math.cos(math.radians(45.0)):
            at.append(s[j[k]])
    if not at:
        return 0
    at = np.sort(at)
    return 1 + int((np.diff(at) > rho).sum())


def _attempt(S: _Surface, fraction: float, validate):
    """(CreaseTrace, validated) with the ridge candidates above ``fraction`` of the peak:
    the best refined candidate, or with ``validate`` the first that passes it (then up to
    ``MAX_EXTRA_REFINED`` more raw traces are refined)."""
    cands, pending, failures, every = [], [], [], []
    for sign in (1, -1):
        raw = _raw_traces(S, sign, fraction)
        for _, tr in raw[:N_REFINED]:
            c = _refine_trace(S, tr, sign, failures)
            if c is not None:
                cands.append(c)
        pending.extend((score, tr, sign) for score, tr in raw[N_REFINED:])
        every.extend(tr for _, tr in raw)
    cands.sort(key=lambda c: -c[0])
    if not cands:
        if failures:
            f = float(np.nanmax(failures)) if np.any(np.isfinite(failures)) else math.nan
            return CreaseTrace(False, f"the ridges found are not folds (largest median bend {f:.3g} deg, "
                                      f"need {MIN_FOLD_DEG} deg)"), False
        return CreaseTrace(False, "no sharp ridge in the curvature map (is this an accordion?)"), False
    first = _finish(S, cands[0])
    if validate is None or (first and validate(first)):
        return first, bool(first)
    for c in cands[1:]:
        ct = _finish(S, c)
        if ct and validate(ct):
            return ct, True
    # none of the first candidates is the central crease: refine the other raw traces, those
    # that cross the most other ridges first (the central crease crosses the N transverse
    # creases; a stretch of a transverse crease crosses the central one only)
    pending.sort(key=lambda p: (-_crossings(p[1], every, S.rho), -p[0]))
    for _, tr, sign in pending[:MAX_EXTRA_REFINED]:
        c = _refine_trace(S, tr, sign, failures)
        if c is not None:
            ct = _finish(S, c)
            if ct and validate(ct):
                return ct, True
    return first, False
