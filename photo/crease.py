"""The central crease in a side photo: the silhouette's side opposite the free
edges, refined to sub-pixel precision at full resolution.

1. The outer contour of the sheet's mask (working resolution) is smoothed and
   resampled; its four corners (the two ends of the crease and of the free edges,
   where the silhouette turns by ~90 deg) split it into four sides.  The two long
   sides are the crease and the free edges; the crease is the one farther along
   ``up`` (default: image up, so any roll up to +-90 deg works).
2. Each crease sample is moved along the contour's normal to where the full
   resolution grey profile crosses the mid level between the local inside and
   outside levels (a Devernay-like sub-pixel edge; unbiased for a symmetric blur,
   spread ~0.03-0.2 px measured in ``shared/research/photo-and-circle-fits.md``).
   The profile's slope gives the edge blur.

References
----------
Devernay, F. (1995). A non-maxima suppression method for edge detection with
sub-pixel accuracy. INRIA RR-2724.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np
from scipy import ndimage

from accordion.polyline import resample

__all__ = ["CreaseTrace", "trace_crease", "MAX_INNER_TURN_DEG"]

#: Largest turn (over the corner-detection window) allowed inside the crease.
MAX_INNER_TURN_DEG = 30.0
#: The crease is at least this fraction of the silhouette's outline (a thin band:
#: ~45%; faces 10x longer than the crease: ~5%... we require 8%).
MIN_CREASE_FRACTION = 0.08
#: Sharp corners examined on the silhouette (an ideal one has 4).
MAX_CORNERS = 12
#: Relative sagitta below which a side counts as straight (an arc of ~8 deg).
STRAIGHT_SAGITTA = 0.02


@dataclass(frozen=True)
class CreaseTrace:
    """The crease found in a photo (full-resolution px, x right, y down).

    Attributes
    ----------
    success : bool
    message : str
    points : (n, 2) float ndarray
        Sub-pixel crease points, ordered from the left end to the right end (as
        seen with ``up`` pointing up).
    ends : (2, 2) float ndarray
        The silhouette's corners at the two ends of the crease.
    length_px : float
        Crease length from corner to corner along the points.
    blur_px : float
        Median Gaussian sigma of the edge profiles.
    contrast : float
        Median grey step across the crease edge (0..1 scale).
    free_edge_dir : (2,) float ndarray
        Unit direction from the crease towards the free edges (image frame).
    contour : (m, 2) float ndarray
        The whole silhouette contour (full-resolution px), for overlays.
    warnings : tuple of str
    """

    success: bool
    message: str
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    ends: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)))
    length_px: float = math.nan
    blur_px: float = math.nan
    contrast: float = math.nan
    free_edge_dir: np.ndarray = field(default_factory=lambda: np.array([0.0, 1.0]))
    contour: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    warnings: tuple = ()

    def __bool__(self) -> bool:
        return bool(self.success)


def _relative_sagitta(P: np.ndarray) -> float:
    """Largest distance of a polyline from its chord, over the chord length."""
    c = P[-1] - P[0]
    L = float(np.linalg.norm(c))
    if L <= 0:
        return 0.0
    nrm = np.array([-c[1], c[0]]) / L
    return float(np.abs((P - P[0]) @ nrm).max() / L)


def _corners(C: np.ndarray, k: int, n_corners: int = 4, min_deg: float = 35.0) -> np.ndarray:
    """Indices of the sharpest turns of a closed polyline (turning over +-k samples)."""
    a = C - np.roll(C, k, axis=0)
    b = np.roll(C, -k, axis=0) - C
    turn = np.abs(np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], np.einsum("ij,ij->i", a, b)))
    order = np.argsort(-turn)
    picked: list[int] = []
    n = len(C)
    for i in order:
        if turn[i] < math.radians(min_deg) or len(picked) == n_corners:
            break
        if all(min(abs(i - j), n - abs(i - j)) > 2 * k for j in picked):
            picked.append(int(i))
    return np.sort(np.array(picked, dtype=int))


def trace_crease(
    grey: np.ndarray,
    mask_work: np.ndarray,
    scale: float,
    *,
    up: tuple[float, float] = (0.0, -1.0),
    noise: float = 0.0,
) -> CreaseTrace:
    """Locate the central crease on the silhouette and refine it at full resolution.

    Parameters
    ----------
    grey : (H, W) float ndarray, 0..1
        Full-resolution luminance.
    mask_work : (h, w) bool ndarray
        The sheet's silhouette at working resolution.
    scale : float
        Working / full resolution.
    up : (2,) float ndarray
        Image direction from the free edges towards the crease ((0, -1) = up).
    noise : float
        Noise sigma of ``grey`` (for rejecting flat profiles).

    Returns
    -------
    CreaseTrace
        Falsy with a reason when the silhouette has no crease-like side or the crease
        is cut by the frame.
    """
    H, W = grey.shape
    cnts, _ = cv2.findContours(mask_work.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not cnts:
        return CreaseTrace(False, "the sheet has no outline")
    c = max(cnts, key=cv2.contourArea)[:, 0, :].astype(float)
    # to full resolution (pixel centres)
    c = (c + 0.5) / scale - 0.5
    if len(c) < 40:
        return CreaseTrace(False, "the sheet is too small in the image")
    perim = float(np.sum(np.linalg.norm(np.diff(np.vstack([c, c[:1]]), axis=0), axis=1)))
    step = max(1.0, perim / 4000.0)
    n = int(perim / step)
    closed = np.vstack([c, c[:1]])
    C = resample(closed, n + 1)[:-1]
    Cs = ndimage.gaussian_filter1d(C, sigma=2.0, axis=0, mode="wrap")
    # orientation: make the contour counter-clockwise in (x, y-down) => signed area < 0
    area = 0.5 * np.sum(Cs[:, 0] * np.roll(Cs[:, 1], -1) - np.roll(Cs[:, 0], -1) * Cs[:, 1])
    if area > 0:
        Cs = Cs[::-1].copy()
    # Turning window: short enough to separate the two corners at each end of a thin
    # silhouette (band thickness ~ area / half-perimeter), at most 1/150 of the outline.
    band = abs(area) / (0.5 * perim)
    k = int(max(2, min(n // 150, band / (3.0 * step))))
    idx = _corners(Cs, k, n_corners=MAX_CORNERS)
    up = np.asarray(up, float) / np.linalg.norm(up)
    warn: list[str] = []
    if len(idx) < 4:
        return CreaseTrace(False, f"the silhouette has {len(idx)} sharp corners, not the 4 of a folded "
                           "accordion seen from the side (ends of the crease and of the free edges)")
    nc = len(idx)
    sides = [np.arange(idx[j], idx[(j + 1) % nc] + (n if j == nc - 1 else 0)) % n for j in range(nc)]
    hmean = [float(np.mean(Cs[sd] @ up)) for sd in sides]
    if nc == 4:
        # Which opposite pair is crease + free edges?  The end edges are single straight
        # face edges; the crease and the free edges bend (they are arcs of kinks).  So the
        # more curved pair (relative sagitta) wins; when both pairs are nearly straight
        # (a flat sheet), the pair lying one above the other along `up` wins.  (Choosing
        # the longer pair fails when the faces are longer than the crease.)
        pairs = [(0, 2), (1, 3)]
        sag = [_relative_sagitta(Cs[sd]) for sd in sides]
        bend = [sag[a] + sag[b] for a, b in pairs]
        if max(bend) > 2 * STRAIGHT_SAGITTA:
            pair = pairs[int(np.argmax(bend))]
        else:
            pair = max(pairs, key=lambda p: abs(hmean[p[0]] - hmean[p[1]]))
        crease_side = sides[max(pair, key=lambda j: hmean[j])]
    else:
        # More sharp corners than an ideal silhouette has (spiky free edges, folded face
        # corners): the crease is the long, curved side lying highest along `up` (end edges
        # are straight; with no curved long side, the highest long side).
        long_ = [j for j, sd in enumerate(sides) if len(sd) >= 0.1 * n]
        curved = [j for j in long_ if _relative_sagitta(Cs[sides[j]]) >= STRAIGHT_SAGITTA]
        pool = curved or long_
        if not pool:
            return CreaseTrace(False, f"the silhouette has {nc} sharp corners and no long side that could be "
                               "the crease")
        crease_side = sides[max(pool, key=lambda j: hmean[j])]
    P = Cs[crease_side]
    if len(P) < MIN_CREASE_FRACTION * n:
        return CreaseTrace(False, f"the side taken for the crease is only {100 * len(P) / n:.0f}% of the "
                           "silhouette's outline: the sheet is not fully segmented (low contrast?)")
    # The crease turns gently at each vertex; a sharp turn inside it means the corners
    # were misread (e.g. an end edge taken for part of the crease): refuse.
    if len(P) > 4 * k + 2:
        a = P[2 * k: -k] - P[k: -2 * k]
        b = P[3 * k:] - P[2 * k: -k]
        inner = np.abs(np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], np.einsum("ij,ij->i", a, b)))
        if inner.size and inner.max() > math.radians(MAX_INNER_TURN_DEG):
            return CreaseTrace(False, f"the silhouette is ambiguous: the side taken for the crease turns by "
                               f"{math.degrees(inner.max()):.0f} deg somewhere (more than "
                               f"{MAX_INNER_TURN_DEG:.0f}); check the framing, lighting and --up-deg")
    corner_a, corner_b = Cs[crease_side[0]], Cs[crease_side[-1]]
    # outward normals (contour counter-clockwise with y down => outward is the left normal)
    T = np.gradient(P, axis=0)
    T /= np.maximum(np.linalg.norm(T, axis=1, keepdims=True), 1e-12)
    Nout = np.column_stack([T[:, 1], -T[:, 0]])
    if np.mean(Nout @ up) < 0:
        Nout = -Nout
    free_dir = -up if float(np.mean(Cs @ up)) < float(np.mean(P @ up)) else up
    # Crease cut by the frame?
    margin = 2.0
    on_border = (P[:, 0] < margin) | (P[:, 1] < margin) | (P[:, 0] > W - 1 - margin) | (P[:, 1] > H - 1 - margin)
    if on_border.any():
        return CreaseTrace(False, "the crease is cut by the image frame: reframe so that the whole sheet "
                           "is visible")
    # Sub-pixel refinement along the normals.
    half = max(6.0, 3.0 / scale)
    ts = np.arange(-half, half + 1e-9, 0.5)
    # drop samples next to the corners (rounded by blur, the end edges enter the profiles)
    sarc = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))])
    keep = (sarc > 1.5 * half) & (sarc < sarc[-1] - 1.5 * half)
    P, Nout, sarc = P[keep], Nout[keep], sarc[keep]
    if len(P) < 20:
        return CreaseTrace(False, "the crease is too short in the image")
    X = P[:, None, :] + ts[None, :, None] * Nout[:, None, :]
    prof = ndimage.map_coordinates(grey, [X[..., 1].ravel(), X[..., 0].ravel()], order=1,
                                   mode="nearest").reshape(X.shape[:2])
    m = len(ts)
    inner = np.median(prof[:, : m // 4], axis=1)
    outer = np.median(prof[:, -m // 4:], axis=1)
    mid = 0.5 * (inner + outer)
    d = prof - mid[:, None]
    sgn = np.sign(d)
    cross = (sgn[:, :-1] * sgn[:, 1:]) <= 0
    # crossing nearest the centre
    centre = np.abs(ts[:-1] + 0.25)
    cand = np.where(cross, centre[None, :], np.inf)
    j = np.argmin(cand, axis=1)
    ok = np.isfinite(cand[np.arange(len(j)), j])
    d0, d1 = d[np.arange(len(j)), j], d[np.arange(len(j)), j + 1]
    frac = np.where(np.abs(d1 - d0) > 0, d0 / (d0 - d1), 0.5)
    t_edge = ts[j] + 0.5 * frac
    contrast = np.abs(inner - outer)
    ok &= contrast > max(2.5 * noise, 1e-3)
    if ok.sum() < 20:
        return CreaseTrace(False, "the crease edge has too little contrast to be located")
    # blur from the maximum slope: sigma = step / (sqrt(2 pi) slope)
    slope = np.abs(np.diff(prof, axis=1)).max(axis=1) / 0.5
    blur = contrast / (math.sqrt(2 * math.pi) * np.maximum(slope, 1e-12))
    pts = P + t_edge[:, None] * Nout
    pts, sarc = pts[ok], sarc[ok]
    # orient from left to right as seen with `up` pointing up
    right = np.array([-up[1], up[0]])  # up=(0,-1) -> right=(1,0)
    if (pts[-1] - pts[0]) @ right < 0:
        pts = pts[::-1]
        corner_a, corner_b = corner_b, corner_a
    length = float(np.linalg.norm(pts[0] - corner_a) + np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1))
                   + np.linalg.norm(corner_b - pts[-1]))
    full = Cs
    return CreaseTrace(
        success=True, message="ok", points=pts, ends=np.vstack([corner_a, corner_b]), length_px=length,
        blur_px=float(np.median(blur[ok])), contrast=float(np.median(contrast[ok])),
        free_edge_dir=free_dir, contour=full, warnings=tuple(warn),
    )
