"""The deformation regime measured on a scanned accordion: the two shape numbers of
:mod:`accordion.regime` (free-edge crease tips out of plane, twist contrast along the
face next to the middle transverse crease), read off the scan's points and decided by the
same rule as a simulated state (:mod:`sim.regime`).

Coordinates from the extracted central crease: every scan point gets the arc length
``s`` of its nearest point on the crease, its distance ``r`` to the crease (the distance
from the crease in the sheet, for faces that bend little) and the flank it lies on (the
sign along the normal of the crease's plane).  Near a junction arc length is no
coordinate (every point in the wedge beyond a vertex of the crease polyline has the same
nearest point), so there the points are placed by ``u``, their coordinate along the
crease's tangent at the junction.

* Junctions (:func:`_junctions`): evenly spaced over the crease (which reaches the
  sheet's ends), each moved onto the fold of its transverse crease found next to the
  central crease.  The count of junctions that show a fold tells a central crease from
  a ridge that only looks like one (analyze-scan refuses below half).
* Tips: on each flank and for each junction, the free edge is the farthest point from
  the crease in each thin slice of u; the tip is the corner of that edge polyline (its
  farthest point from the chord joining the window's ends, a face wide).  Tips hidden by
  holes are left out; a set of fewer than 4 tips counts as flat (as in the simulation,
  which has no more for N < 7), but a set cut below 4 by holes is not measured.
* Twist: on each flank of the two faces next to the middle transverse crease (which end
  of the crease is the simulation's start is unknown; in a symmetric sheet they are
  mirror images), the points are cut into strips of r; in each strip both transverse
  creases are located as the fold of a two-plane fit in (u, r) (:func:`_kink`), and the
  chord between them is the direction of the material line across the face, as the
  simulation's chord joins the creases' mesh nodes.  At r = 0 it is the central crease's
  own chord between the junctions.  The rotation of the chord with r is the twist
  profile; the contrast's 95% interval comes from the strips' scatter about a smooth
  profile, and I or II is left undecided (null) when the interval holds the threshold.

Measured against exact surfaces in ``tests/scan/test_regime.py`` and against the
simulation's own numbers on scans of its states in ``tests/scan/test_state_scan.py`` and
``benchmarks/scan_regime.py``.
"""

from __future__ import annotations

import math
import time

import numba as nb
import numpy as np
from scipy.ndimage import median_filter
from scipy.optimize import least_squares
from scipy.spatial import cKDTree

from accordion.plane import fit_plane
from accordion.polyline import densify
from accordion.regime import (
    BUCKLING_TOL,
    FACET_CONTRAST,
    decide_regime,
    edge_out_of_plane,
    rotation_profile,
    twist_contrast,
)

__all__ = ["measure_regime", "material_coordinates"]

#: Strips of r for the twist profile: at least this many point spacings wide ...
STRIP_SPACINGS = 3.0
#: ... and at least this fraction of l.
STRIP_FRACTION = 1.0 / 12.0
#: A strip needs this many points.
MIN_STRIP_POINTS = 12
#: The fold at a transverse crease is searched within this fraction of w of the
#: junction's s, each trial fitted to the points within KINK_SPACINGS point spacings (at
#: least KINK_FRACTION of w) of it; each side of it needs MIN_END_POINTS points.
KINK_SEARCH = 0.25
KINK_SPACINGS = 4.0
KINK_FRACTION = 0.5
MIN_END_POINTS = 6
#: A strip whose fold lies more than this many spacings off the smooth line through the
#: other strips' folds is evaluated on that line instead.
FOLD_LINE_TOL = 2.0
#: A strip of a twist profile off the smooth profile by more than this many robust
#: standard deviations is dropped.
PROFILE_OUTLIER = 4.0
#: Junctions: each transverse crease's fold is searched within this fraction of w of the
#: even spacing, in the band of distances (fractions of w) from the central crease.
JUNCTION_SEARCH = 0.25
JUNCTION_BAND = (0.15, 0.6)
#: A transverse crease's fold bends the surface by at least this much more than the face
#: half a face away, degrees.
MIN_JUNCTION_BEND = 3.0
#: Coarse sampling of the crease for the first nearest-sample search, mm.
COARSE_MM = 1.0
#: The distances between free-edge tips of neighbouring transverse creases (each one face
#: edge, w long in the sheet) must be alike: largest over smallest at most
#: ``TIP_CHORD_SPREAD``, and none below ``MIN_TIP_CHORD`` w, else the flank's tips are not
#: trusted.  Measured: 0.85-1.05 w on scans of regime I states and of the idealised buckled
#: edges (spread <= 1.24), 1.32-1.42 w on the idealised pleat-0.2 surface (not isometric;
#: 1.08), 0.0-3.7 w (spread 2.4 to inf) where tips were found off their creases on
#: long-faced states.
TIP_CHORD_SPREAD = 1.35
MIN_TIP_CHORD = 0.6


def material_coordinates(P: np.ndarray, crease: np.ndarray, step: float):
    """Arc length along the crease, distance to it and side for each point.

    Parameters
    ----------
    P : (n, 3) float ndarray, mm
    crease : (k, 3) float ndarray, mm
        The central crease, ordered.
    step : float, mm
        Sampling of the crease for the nearest-point search.

    Returns
    -------
    s, r : (n,) float ndarray, mm
    side : (n,) int ndarray
        +1 or -1: the flank the point lies on.
    dense : (j, 3) float ndarray
        The crease as sampled, with ``s_dense`` (j,) its arc length.
    s_dense : (j,) float ndarray
    """
    C = np.asarray(crease, float)
    seg = np.linalg.norm(np.diff(C, axis=0), axis=1)
    dense = densify(C, max(1, int(math.ceil(seg.max() / step))))
    s_dense = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))])
    idx = _nearest_sample(P, dense, s_dense)
    v = P - dense[idx]
    normal = fit_plane(C).normal
    side = np.where(v @ normal >= 0, 1, -1)
    return s_dense[idx], np.linalg.norm(v, axis=1), side, dense, s_dense


def _nearest_sample(P, dense, s_dense, coarse_mm=COARSE_MM):
    """Index of the nearest sample of the densely sampled crease for each point.

    A KD-tree over thousands of samples on a line is slow for points far from it (all the
    samples within the point's distance are visited: 80 s for a 1M-vertex scan with its
    crease sampled at 0.04 mm), so the nearest sample of a coarse subsampling (every
    ``coarse_mm``) is found first and the nearest dense sample is searched within four
    coarse steps of it.  The same sample as the full search except where the distance to
    the crease is flat along it (points far from a nearly straight crease, whose polyline
    wiggles): measured on the 1M-vertex benchmark scan (benchmarks/scan_1m.py), 99.97% of
    the points get the same sample, the rest lie 40-50 mm from the crease and are at most
    0.08 mm further from the sample chosen (1.3 s against ~75 s).
    """
    ds = float(np.median(np.diff(s_dense))) if len(s_dense) > 1 else 1.0
    m = max(1, int(coarse_mm / max(ds, 1e-12)))
    _, ic = cKDTree(dense[::m]).query(P, workers=-1)
    return _refine_nearest(np.ascontiguousarray(P, dtype=float), np.ascontiguousarray(dense), ic * m, 4 * m)


@nb.njit(parallel=True, cache=True)
def _refine_nearest(P, dense, start, half):
    idx = np.empty(len(P), dtype=np.int64)
    for i in nb.prange(len(P)):
        best = np.inf
        bi = start[i]
        for j in range(max(start[i] - half, 0), min(start[i] + half + 1, len(dense))):
            d = (P[i, 0] - dense[j, 0]) ** 2 + (P[i, 1] - dense[j, 1]) ** 2 + (P[i, 2] - dense[j, 2]) ** 2
            if d < best:
                best = d
                bi = j
        idx[i] = bi
    return idx


def _tip(P, u, r, w, spacing):
    """Corner of the free edge near a junction (``u``: the points' coordinate along the
    crease's tangent there), or None."""
    sel = np.flatnonzero(np.abs(u) < 0.5 * w)
    if len(sel) < 10:
        return None
    bins = np.floor(u[sel] / spacing).astype(int)
    order = np.lexsort((-r[sel], bins))  # per bin, the farthest point first
    first = np.concatenate([[True], np.diff(bins[order]) != 0])
    edge = sel[order[first]]
    edge = edge[np.argsort(u[edge])]
    # the free edge is where the sheet ends: drop the slices that fall short of their
    # neighbours (a hole at the edge), keep the edge's own smooth rise and fall
    if len(edge) < 6:
        return None
    re = r[edge]
    edge = edge[re > median_filter(re, size=7, mode="nearest") - max(2.0 * spacing, 0.05 * w)]
    if len(edge) < 6:
        return None
    left, right = edge[u[edge] < -0.25 * w], edge[u[edge] > 0.25 * w]
    near = edge[np.abs(u[edge]) <= 0.25 * w]
    if len(left) == 0 or len(right) == 0 or len(near) < 3:
        return None
    a, b = P[left].mean(axis=0), P[right].mean(axis=0)
    e = (b - a) / max(np.linalg.norm(b - a), 1e-12)
    d = P[near] - a
    dist = np.linalg.norm(d - np.outer(d @ e, e), axis=1)
    k = int(np.argmax(dist))
    if not 0 < k < len(near) - 1:
        return None  # the corner is not inside the window: hidden or no corner
    return P[near[k]]


def _fold_design(u, r, r_c, ut, quadratic):
    v = u - ut
    lo, hi = np.minimum(v, 0.0), np.maximum(v, 0.0)
    cols = [np.ones_like(v), r - r_c, lo, hi] + ([lo * lo, hi * hi] if quadratic else [])
    return np.column_stack(cols)


def _kink(P, u, r, r_c, half, reach, step):
    """The point of a transverse crease at the distance r_c from the central crease.

    The points of a strip near the crease (``u``: coordinate along the central crease's
    tangent at the junction, ``r``: distance to the central crease; those within
    ``reach`` of the fold) are fitted by two planes meeting on the fold,
    p = c + e (r - r_c) + d1 min(u - u*, 0) + d2 max(u - u*, 0) (least squares in all
    three coordinates), u* on a grid of ``step`` within ``half`` of the junction (the
    crease drifts from it along a twisting face), the best refined by a parabola.  The
    faces bend near the fold, so the point is then taken from the same fit with a
    quadratic term on each side at that u* (with u* free too, the quadratic terms trade
    off against it and noise moves it by millimetres).  Returns (c, u*, bend): bend is
    the angle between the two planes' slopes across the fold, degrees (near 0 where
    there is no fold).  None when either side has fewer than ``MIN_END_POINTS`` points."""
    trials = np.arange(-half, half + 0.5 * step, step)
    sse = np.full(len(trials), np.inf)
    for k, ut in enumerate(trials):
        q = np.abs(u - ut) < reach
        v = u[q] - ut
        if (v < 0).sum() < MIN_END_POINTS or (v >= 0).sum() < MIN_END_POINTS:
            continue
        M = _fold_design(u[q], r[q], r_c, ut, False)
        coef, *_ = np.linalg.lstsq(M, P[q], rcond=None)
        sse[k] = float(np.sum((M @ coef - P[q]) ** 2)) / q.sum()
    k = int(np.argmin(sse))
    if not np.isfinite(sse[k]):
        return None
    ut = float(trials[k])
    if 0 < k < len(trials) - 1 and np.all(np.isfinite(sse[k - 1:k + 2])):
        den = sse[k - 1] - 2 * sse[k] + sse[k + 1]
        if den > 0:
            ut += float(np.clip(0.5 * (sse[k - 1] - sse[k + 1]) / den, -0.5, 0.5)) * step
    q = np.abs(u - ut) < reach
    return _fold_point(P, u, r, r_c, ut, reach), ut, _fold_bend(P[q], u[q], r[q], r_c, ut)


def _fold_bend(P, u, r, r_c, ut):
    """Angle between the two planes' slopes across a fold at u* = ``ut`` (the two-plane
    fit of :func:`_kink` to all of these points), degrees; near 0 where there is no fold."""
    d1, d2 = np.linalg.lstsq(_fold_design(u, r, r_c, ut, False), P, rcond=None)[0][2:4]
    return float(np.degrees(rotation_profile(np.stack([d1, d2]))[1]))


def _fold_point(P, u, r, r_c, ut, reach):
    """The crease point at u* = ``ut`` and r = r_c: the two-sided fit of :func:`_kink`
    with a quadratic term on each side, at that u*."""
    q = np.abs(u - ut) < reach
    M = _fold_design(u[q], r[q], r_c, ut, True)
    return np.linalg.lstsq(M, P[q], rcond=None)[0][0]


def _smooth_folds(found, spacing):
    """Where each strip put the fold, u*(r), should be a smooth line (the transverse
    crease): fit a quadratic in r (twice, the second time without the strips more than
    ``FOLD_LINE_TOL`` spacings off the first fit) and return the fitted u* of every strip
    with a mask of the strips whose own u* was that far off (noise, a hole or the
    neighbouring face's bend moved them)."""
    rr = np.array([f[0] for f in found])
    uu = np.array([f[1] for f in found])
    if len(rr) < 4:
        return uu, np.zeros(len(rr), bool)
    deg = 2 if len(rr) >= 6 else 1
    good = np.ones(len(rr), bool)
    for _ in range(2):
        fit = np.polyval(np.polyfit(rr[good], uu[good], deg), rr)
        good = np.abs(uu - fit) <= FOLD_LINE_TOL * spacing
        if good.sum() < deg + 2:
            return uu, np.zeros(len(rr), bool)
    return fit, ~good


def _clean_profile(rr, phi):
    """Drop the strips whose rotation is off a smooth profile by more than
    ``PROFILE_OUTLIER`` robust standard deviations (at least 0.02 rad): a strip cut by a
    hole or by the sheet's edge puts a fold where there is none, and the last strip sets
    the far twist.  The smooth profile is a quadratic in r fitted with a Cauchy loss (one
    bad strip pulls a least-squares fit enough to hide itself).  The chord at r = 0 is
    kept."""
    if len(rr) < 6:
        return rr, phi
    scale = max(0.01, 0.05 * float(np.ptp(phi)))
    fit = least_squares(lambda c: np.polyval(c, rr) - phi, np.polyfit(rr, phi, 2), loss="cauchy", f_scale=scale)
    res = np.polyval(fit.x, rr) - phi
    sig = 1.4826 * float(np.median(np.abs(res - np.median(res))))
    keep = np.abs(res) <= max(PROFILE_OUTLIER * sig, 0.02)
    keep[0] = True
    return (rr[keep], phi[keep]) if keep.sum() >= 5 else (rr, phi)


def _contrast_interval(profiles, w, n_draws: int = 400):
    """95% interval of :func:`twist_contrast` from the scatter of each profile's strips
    about a quadratic in r (strip errors taken as independent; Monte Carlo, fixed seed)."""
    rng = np.random.default_rng(0)
    sig = []
    for rr, phi in profiles:
        rr, phi = np.asarray(rr), np.asarray(phi)
        if len(rr) > 4:
            res = phi - np.polyval(np.polyfit(rr, phi, 2), rr)
            sig.append(float(np.sqrt(np.sum(res ** 2) / (len(rr) - 3))))
        else:
            sig.append(float("nan"))
    if not all(np.isfinite(sig)):
        return None
    draws = []
    for _ in range(n_draws):
        c = twist_contrast([(rr, np.asarray(phi) + sg * rng.standard_normal(len(phi)))
                            for (rr, phi), sg in zip(profiles, sig, strict=True)], w)
        if c is not None:
            draws.append(c)
    if len(draws) < 0.9 * n_draws:
        return None
    return [float(np.percentile(draws, 2.5)), float(np.percentile(draws, 97.5))]


def _fold_strength(P, s, r, side, dense, s_dense, s_query, w, spacing):
    """Bend (degrees, mean over the flanks) of the surface across the line through each
    point ``s_query`` of the crease, perpendicular to it, next to the crease (distances
    ``JUNCTION_BAND`` w): the two-plane fit of :func:`_kink` with the fold held at u = 0.
    It peaks where a transverse crease leaves the central one."""
    band = (r > JUNCTION_BAND[0] * w) & (r < JUNCTION_BAND[1] * w)
    reach = max(KINK_SPACINGS * spacing, KINK_FRACTION * w)
    flanks = []
    for sd in (-1, 1):
        idx = np.flatnonzero(band & (side == sd))
        flanks.append((idx[np.argsort(s[idx])], np.sort(s[idx])))
    out = np.zeros(len(s_query))
    for k, sq in enumerate(s_query):
        J, T = _junction_frame(dense, s_dense, sq, w)
        bends = []
        for idx, ss in flanks:
            q = idx[np.searchsorted(ss, sq - reach):np.searchsorted(ss, sq + reach)]
            u = (P[q] - J) @ T
            if (u < 0).sum() < MIN_END_POINTS or (u >= 0).sum() < MIN_END_POINTS:
                continue
            bends.append(_fold_bend(P[q], u, r[q], float(np.mean(r[q])), 0.0))
        out[k] = np.mean(bends) if bends else 0.0
    return out


def _junctions(P, s, r, side, dense, s_dense, N, w, spacing):
    """Arc lengths of the N junctions along the crease, and how many show a fold.

    The crease is smoothed over a support, which rounds its corners when w is a few
    supports (its detected vertices can sit half a face off: seen on simulated scans with
    w = 10 mm), and it may not reach both of the sheet's ends.  The junctions are w apart
    (the crease does not stretch), so their offset is the one that puts the most fold
    under them (:func:`_fold_strength` on a grid of half a spacing along the crease);
    then each moves to the fold of its own transverse crease (:func:`_kink` on both
    flanks, within ``JUNCTION_SEARCH`` w; the median of the folds that bend by
    ``MIN_JUNCTION_BEND`` more than the surface half a face away).  Returns (s_j, n_folded): n_folded counts the
    junctions where a fold was found on at least one flank (a ridge that is not the
    central crease has none)."""
    length = float(s_dense[-1])
    grid = np.arange(0.0, length, 0.5 * spacing)
    strength = _fold_strength(P, s, r, side, dense, s_dense, grid, w, spacing)
    i = np.arange(1, N + 1)
    lo = min(0.0, length - (N + 1) * w) - 0.5 * w  # the first junction's s is offsets + w
    offsets = np.arange(lo, max(lo, 0.5 * w) + 0.25 * spacing, 0.5 * spacing)
    score = [np.interp(o + i * w, grid, strength, left=0.0, right=0.0).sum() for o in offsets]
    s_j = offsets[int(np.argmax(score))] + i * w
    band = (r > JUNCTION_BAND[0] * w) & (r < JUNCTION_BAND[1] * w)
    out = s_j.copy()
    n_folded = 0
    for k, sj in enumerate(s_j):
        J, T = _junction_frame(dense, s_dense, sj, w)
        # the surface bends across any line on a curved flank: a fold must bend more than
        # the face does half a face away
        background = float(np.max(np.interp([sj - 0.5 * w, sj + 0.5 * w], grid, strength)))
        found = []
        for sd in (-1, 1):
            q = np.flatnonzero(band & (side == sd) & (np.abs(s - sj) < 0.75 * w))
            if len(q) < MIN_STRIP_POINTS:
                continue
            kk = _kink(P[q], (P[q] - J) @ T, r[q], float(np.mean(r[q])), JUNCTION_SEARCH * w,
                       max(KINK_SPACINGS * spacing, KINK_FRACTION * w), 0.5 * spacing)
            if (kk is not None and abs(kk[1]) < JUNCTION_SEARCH * w - spacing
                    and kk[2] - background >= MIN_JUNCTION_BEND):
                found.append(kk[1])
        if found:
            out[k] = sj + float(np.median(found))
            n_folded += 1
    return out, n_folded


def _junction_frame(dense, s_dense, s_j, w):
    """Point and unit tangent (the chord over +-w/4) of the crease at arc length s_j."""
    def at(s):
        return dense[int(np.argmin(np.abs(s_dense - s)))]
    T = at(s_j + 0.25 * w) - at(s_j - 0.25 * w)
    return at(s_j), T / max(np.linalg.norm(T), 1e-12)


def measure_regime(vertices: np.ndarray, crease: np.ndarray, N: int, w: float,
                   spacing: float | None = None) -> dict:
    """Regime of a scanned accordion and the numbers it was decided on.

    Parameters
    ----------
    vertices : (n, 3) float ndarray, mm
        Cleaned scan vertices (outliers removed).
    crease : (k, 3) float ndarray, mm
        The central crease, ordered, reaching the sheet's ends
        (:func:`scan.crease.extract_crease`).
    N : int
    w : float, mm
    spacing : float, optional, mm
        Point spacing of the scan (default: median nearest-neighbour distance).

    Returns
    -------
    dict: ``regime`` ('I', 'II', 'III' or None), ``basis``, ``edge_out_of_plane``
    [flank -1, flank +1] (None where holes left fewer than 4 tips of a set that N has),
    ``n_tips`` per flank, ``twist_contrast``, ``twist`` (``r_mm``, ``phi_rad`` per flank),
    ``twist_contrast_ci95``, the thresholds, ``tip_chord_over_w`` per flank (the smallest
    and largest distance between the tips of neighbouring transverse creases, over w: a
    flank where they differ by more than ``TIP_CHORD_SPREAD`` or one is below
    ``MIN_TIP_CHORD`` is not measured, its ``edge_out_of_plane`` None),
    ``n_junction_folds`` (junctions where a
    transverse crease's fold was found, :func:`_junctions`; a ridge that is not the
    central crease has few), ``junction_s_mm`` (the N junctions' arc lengths along
    ``crease`` from its first point, mm; may lie beyond its ends when it does not reach
    them) and ``elapsed_s`` (wall time of this measurement).
    """
    t0 = time.perf_counter()
    P = np.asarray(vertices, float)
    P = P[np.all(np.isfinite(P), axis=1)]
    if spacing is None:
        dnn, _ = cKDTree(P).query(P, k=2)
        spacing = float(np.median(dnn[:, 1]))
    s, r, side, dense, s_dense = material_coordinates(P, crease, 0.25 * spacing)
    s_j, n_folded = _junctions(P, s, r, side, dense, s_dense, N, w, spacing)
    frames = [_junction_frame(dense, s_dense, sj, w) for sj in s_j]
    L = (N + 1) * w
    # free-edge tips
    dev, n_tips, chords = [], [], []
    for sd in (-1, 1):
        on = np.flatnonzero(side == sd)
        found = {}  # junction number -> its tip
        for j, (J, T) in enumerate(frames, start=1):
            near = on[np.abs(s[on] - s_j[j - 1]) < w]
            t = _tip(P[near], (P[near] - J) @ T, r[near], w, spacing)
            if t is not None:
                found[j] = t
        tips = {k: [t for j, t in found.items() if j % 2 == k] for k in (0, 1)}
        n_tips.append(len(found))
        expected = {1: (N + 1) // 2, 0: N // 2}  # odd, even creases
        missing = any(len(tips[k]) < 4 <= e for k, e in expected.items())
        # neighbouring tips are one face edge apart: w along the sheet, so their chord is w
        # or a little less; tips found off their creases are not (long faces: the material
        # coordinate of points 100 mm from a crease curved to R ~ 80 mm folds several faces
        # into the search window)
        ch = [float(np.linalg.norm(found[j + 1] - found[j])) / w for j in found if j + 1 in found]
        chords.append([min(ch), max(ch)] if ch else None)
        inconsistent = bool(ch) and (min(ch) < MIN_TIP_CHORD or max(ch) > TIP_CHORD_SPREAD * min(ch))
        dev.append(None if (missing or inconsistent) else edge_out_of_plane(tips[1], tips[0], L))
    # twist profile on the face next to the middle transverse crease (between junctions
    # m - 1 and m, as the simulation's); which end of the crease is its start is not
    # known, so both faces next to it are measured (mirror images in a symmetric sheet)
    m = (N + 1) // 2
    profiles = {}
    faces = sorted({(m - 1, m), (N + 1 - m, N + 2 - m)})
    for ja, jb in faces:
        if ja < 1 or jb > N:
            continue
        a, b = s_j[ja - 1], s_j[jb - 1]
        (Ja, Ta), (Jb, Tb) = frames[ja - 1], frames[jb - 1]
        chord = Jb - Ja
        half = KINK_SEARCH * (b - a)
        reach = max(KINK_SPACINGS * spacing, KINK_FRACTION * (b - a))
        for sd, flank in ((-1, "left"), (1, "right")):
            sel = np.flatnonzero((side == sd) & (s > a - 0.5 * w) & (s < b + 0.5 * w))
            if len(sel) < MIN_STRIP_POINTS:
                continue
            r_end = float(np.percentile(r[sel], 99.5))
            width = max(STRIP_SPACINGS * spacing, STRIP_FRACTION * r_end)
            edges = np.linspace(0.0, r_end, max(1, int(r_end // width)) + 1)
            strips = []  # (r_c, points, (fold a), (fold b))
            for lo, hi in zip(edges[:-1], edges[1:], strict=True):
                q = sel[(r[sel] >= max(lo, 2.0 * spacing)) & (r[sel] < hi)]
                if len(q) < MIN_STRIP_POINTS:
                    continue
                r_c = float(np.mean(r[q]))
                ka = _kink(P[q], (P[q] - Ja) @ Ta, r[q], r_c, half, reach, 0.5 * spacing)
                kb = _kink(P[q], (P[q] - Jb) @ Tb, r[q], r_c, half, reach, 0.5 * spacing)
                if ka is not None and kb is not None:
                    strips.append((r_c, q, ka, kb))
            rr, dd = [0.0], [chord]
            if strips:
                # each transverse crease is a line: strips whose fold strays from it are
                # evaluated on it instead
                ends = []
                for which, (J, T) in ((2, (Ja, Ta)), (3, (Jb, Tb))):
                    ut, off = _smooth_folds([(s_[0], s_[which][1]) for s_ in strips], spacing)
                    pts = [s_[which][0] if not o else _fold_point(P[s_[1]], (P[s_[1]] - J) @ T, r[s_[1]], s_[0], u_,
                                                                    reach)
                           for s_, u_, o in zip(strips, ut, off, strict=True)]
                    ends.append(pts)
                rr += [s_[0] for s_ in strips]
                dd += [b - a for a, b in zip(*ends, strict=True)]
            if len(rr) >= 3:
                rr, phi = _clean_profile(np.asarray(rr), rotation_profile(np.asarray(dd)))
                profiles[f"face_{ja}_{jb}_{flank}"] = (rr.tolist(), phi.tolist())
    contrast = twist_contrast(list(profiles.values()), w)
    ci = _contrast_interval(list(profiles.values()), w) if contrast is not None else None
    regime, basis = decide_regime(dev, contrast)
    if regime in ("I", "II") and ci is not None and ci[0] <= FACET_CONTRAST <= ci[1]:
        regime, basis = None, (f"twist contrast {contrast:.3g}, 95% interval [{ci[0]:.3g}, {ci[1]:.3g}] "
                               f"contains the faceting threshold {FACET_CONTRAST:g}: I or II not decided")
    return {"regime": regime, "basis": basis, "edge_out_of_plane": dev, "n_tips": n_tips,
            "twist_contrast": contrast, "twist_contrast_ci95": ci,
            "twist": {k: {"r_mm": v[0], "phi_rad": v[1]} for k, v in profiles.items()},
            "buckling_tol": BUCKLING_TOL, "facet_contrast": FACET_CONTRAST, "n_junction_folds": n_folded,
            "tip_chord_over_w": chords, "junction_s_mm": [float(x) for x in s_j], "elapsed_s": time.perf_counter() - t0}
