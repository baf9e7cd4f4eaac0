"""Segmentation of the sheet's silhouette in a side photo.

Method (``method='multi'``, the default): candidate thresholds from Otsu's
two-class and three-class (multi-Otsu) criteria on the lightly smoothed image, for
a bright and a dark sheet; every connected component of every candidate mask is
scored by the mean gradient magnitude along its boundary (a correct silhouette's
boundary runs along the image's real edges; a wrong threshold's runs through
texture and noise).  Components spanning the frame (backdrop, table) are not
candidates.  The highest-scoring component is the sheet.  This is robust to a
table of intermediate grey (where a single Otsu threshold splits backdrop from
table), to illumination gradients (edges are local) and to either polarity.

The alternative ``method='otsu'`` (one global Otsu threshold, bright sheet) is
kept for comparison in ``benchmarks/photo_segmentation.py``.

References
----------
Otsu, N. (1979). A threshold selection method from gray-level histograms. IEEE
Trans. SMC 9, 62-66. doi:10.1109/TSMC.1979.4310076
Liao, P.-S., Chen, T.-S. & Chung, P.-C. (2001). A fast algorithm for multilevel
thresholding. J. Inf. Sci. Eng. 17, 713-727.
Immerkaer, J. (1996). Fast noise variance estimation. CVIU 64, 300-302.
doi:10.1006/cviu.1996.0060
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

__all__ = ["SheetMask", "segment_sheet", "noise_sigma", "to_work_resolution"]

#: The segmentation works on at most this many pixels (the crease is refined at
#: full resolution afterwards).
WORK_PIXELS = 1_200_000
#: A sheet is at least this fraction of the image.
MIN_AREA_FRACTION = 0.002
#: Boundary contrast (mean gradient along the boundary / noise gradient) below which
#: no object is trusted.
MIN_EDGE_SNR = 4.0


@dataclass(frozen=True)
class SheetMask:
    """The sheet's silhouette at working resolution, or a failure that says why.

    Attributes
    ----------
    success : bool
    message : str
    mask : (h, w) bool ndarray
        The sheet at working resolution.
    scale : float
        Working / full resolution (<= 1).
    polarity : {'bright', 'dark'}
    threshold : float
        Grey threshold (0..1) that produced the mask.
    edge_snr : float
        Boundary gradient over the noise's gradient level.
    touches_border : bool
    warnings : tuple of str
    """

    success: bool
    message: str
    mask: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), bool))
    scale: float = 1.0
    polarity: str = ""
    threshold: float = math.nan
    edge_snr: float = math.nan
    touches_border: bool = False
    warnings: tuple = ()

    def __bool__(self) -> bool:
        return bool(self.success)


def noise_sigma(grey: np.ndarray) -> float:
    """Standard deviation of additive white noise of an image (Immerkaer 1996).

    Parameters
    ----------
    grey : (H, W) float ndarray

    Returns
    -------
    float, same unit as ``grey``; nan for an image with no interior pixel (< 3 x 3).
    """
    if grey.ndim != 2 or min(grey.shape) < 3:
        return math.nan
    k = np.array([[1, -2, 1], [-2, 4, -2], [1, -2, 1]], np.float32)
    r = cv2.filter2D(grey.astype(np.float32), -1, k, borderType=cv2.BORDER_REFLECT)[1:-1, 1:-1]
    return float(math.sqrt(math.pi / 2) * np.mean(np.abs(r)) / 6.0)


def to_work_resolution(grey: np.ndarray, pixels: int = WORK_PIXELS) -> tuple[np.ndarray, float]:
    """Downscale (area averaging) to at most ``pixels``; returns (image, scale)."""
    H, W = grey.shape
    s = min(1.0, math.sqrt(pixels / float(H * W)))
    if s >= 1.0:
        return grey.astype(np.float32), 1.0
    w, h = max(1, round(W * s)), max(1, round(H * s))
    return cv2.resize(grey.astype(np.float32), (w, h), interpolation=cv2.INTER_AREA), w / W


def _thresholds(img: np.ndarray) -> list[float]:
    from skimage.filters import threshold_multiotsu, threshold_otsu

    ts = [float(threshold_otsu(img))]
    try:
        ts += [float(t) for t in threshold_multiotsu(img, classes=3)]
    except ValueError:
        pass
    return sorted(set(ts))


def segment_sheet(
    grey: np.ndarray,
    *,
    method: str = "multi",
    polarity: str = "auto",
    exclude: np.ndarray | None = None,
    work_pixels: int = WORK_PIXELS,
) -> SheetMask:
    """Find the sheet's silhouette.

    Parameters
    ----------
    grey : (H, W) float ndarray, 0..1
    method : {'multi', 'otsu'}
        See the module docstring.
    polarity : {'auto', 'bright', 'dark'}
        Whether the sheet is brighter or darker than its surroundings.  'auto' means
        bright (white paint, or mylar catching the light against a dark backdrop):
        a dark search must be asked for, because the pocket of backdrop enclosed by an
        arch and the table is itself a strong dark object (measured: with an automatic
        dark fallback a transparent sheet on a brighter table gave R 72% too small;
        without it the analysis refuses).
    exclude : (H, W) bool ndarray, optional
        Full-resolution pixels to ignore (e.g. a calibration board).
    work_pixels : int

    Returns
    -------
    SheetMask
        Falsy with a reason: no distinct object, two objects, nothing large enough.
    """
    if grey.ndim != 2 or min(grey.shape) < 16:
        return SheetMask(False, f"image of shape {grey.shape} is too small to hold a sheet")
    work, s = to_work_resolution(grey, work_pixels)
    sm = cv2.GaussianBlur(work, (0, 0), 1.0)
    ex = None
    if exclude is not None:
        ex = cv2.resize(exclude.astype(np.uint8), (work.shape[1], work.shape[0]),
                        interpolation=cv2.INTER_NEAREST).astype(bool)
    gx = cv2.Sobel(sm, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(sm, cv2.CV_32F, 0, 1, ksize=3)
    grad = np.hypot(gx, gy)
    # Gradient magnitude of pure noise after the same smoothing: measured on the
    # smoothed noise sigma (Sobel gain 4 sqrt(2)-ish; we use the median gradient of the
    # image as a robust floor as well).
    sig = noise_sigma(work)
    noise_grad = max(sig * 0.9, float(np.median(grad)), 1e-6)
    H, W = work.shape
    min_area = MIN_AREA_FRACTION * H * W
    if method == "otsu":
        from skimage.filters import threshold_otsu

        cands = [(float(threshold_otsu(sm)), "bright")]
    elif method == "multi":
        if polarity == "auto":
            polarity = "bright"
        ts = _thresholds(sm)
        # Strictest threshold first: frame-spanning regions found there (a table
        # brighter than a transparent sheet) are removed from the looser masks, so
        # a sheet resting on the table separates from it.
        cands = [(t, polarity) for t in (sorted(ts, reverse=True) if polarity == "bright" else sorted(ts))]
    else:
        raise ValueError(f"method must be 'multi' or 'otsu', got {method!r}")
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (3, 3))
    scored = []
    spanning = np.zeros((H, W), bool)
    grow = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (7, 7))
    for t, pol in cands:
        b = (sm > t) if pol == "bright" else (sm < t)
        if ex is not None:
            b &= ~ex
        b &= ~spanning
        b = cv2.morphologyEx(b.astype(np.uint8), cv2.MORPH_OPEN, kernel)
        n, lab, stats, _ = cv2.connectedComponentsWithStats(b, connectivity=8)
        if n <= 1:
            continue
        boundary = (b > 0) & (cv2.erode(b, kernel) == 0)
        lb = lab[boundary]
        e_sum = np.bincount(lb, weights=grad[boundary], minlength=n)
        e_cnt = np.bincount(lb, minlength=n)
        for i in range(1, n):
            x, y, ww, hh, area = stats[i]
            if area < min_area or e_cnt[i] == 0:
                continue
            left, top, right, bottom = x <= 0, y <= 0, x + ww >= W, y + hh >= H
            if (left and right) or (top and bottom):
                spanning |= cv2.dilate((lab == i).astype(np.uint8), grow).astype(bool)
                continue  # spans the frame: backdrop or table
            score = e_sum[i] / e_cnt[i] / noise_grad
            scored.append((score, t, pol, i, lab, area, bool(left or right or top or bottom)))
    if not scored:
        return SheetMask(False, "no object found: the image shows no distinct sheet", scale=s)
    # Among the components whose boundary follows real edges (mean gradient at least
    # a third of the best's), the sheet is the largest: small high-contrast objects
    # (a calibration board's squares, labels) lose to the large silhouette.
    top_score = max(x[0] for x in scored)
    strong = [x for x in scored if x[0] >= max(MIN_EDGE_SNR, top_score / 3.0)]
    best = max(strong, key=lambda x: x[5]) if strong else max(scored, key=lambda x: x[0])
    score, t, pol, i, lab, area, touches = best
    if score < MIN_EDGE_SNR:
        return SheetMask(False, f"no distinct object (edge contrast {score:.1f} x noise < {MIN_EDGE_SNR}): "
                         "pure noise, an empty scene or extreme blur", scale=s, edge_snr=score)
    mask = lab == i
    # Two objects: another strong, large component in the same candidate.
    for sc2, t2, p2, i2, _lab2, a2, _ in scored:
        if t2 == t and p2 == pol and i2 != i and a2 > 0.25 * area and sc2 > 0.6 * score:
            return SheetMask(False, "two objects of similar size: crop the photo to one sheet "
                             "(a calibration board must be named with --checkerboard)", scale=s)
    warn = []
    if touches:
        warn.append("the sheet touches the image border")
    # Fill holes (transverse-crease shading, glare) inside the silhouette.
    ff = mask.astype(np.uint8).copy()
    cnts, _ = cv2.findContours(ff, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    filled = np.zeros_like(ff)
    cv2.drawContours(filled, cnts, -1, 1, thickness=-1)
    return SheetMask(True, "ok", filled.astype(bool), s, pol, t, float(score), touches, tuple(warn))
