"""analyze_photo: a side photo -> the central crease, its vertices, R and curvature.

Pipeline: (undistort) -> scale (given / checkerboard / pattern length) -> sheet
silhouette (:mod:`photo.segment`) -> sub-pixel crease (:mod:`photo.crease`) ->
the shared measurement (:func:`accordion.measure.measure_crease`: geometric circle
fit with its 95% interval, vertices, turning angles, Eq. 1) -> curvature profile.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from accordion.measure import CreaseMeasurement, curvature_profile, measure_crease

from .crease import CreaseTrace, trace_crease
from .scale import Checkerboard, find_checkerboard
from .segment import SheetMask, noise_sigma, segment_sheet

__all__ = ["PhotoOptions", "PhotoAnalysis", "analyze_photo", "MAX_BLUR_FRACTION"]

#: Shortest straight piece (px) on which a kink's line can be fitted.
MIN_PIECE_PX = 8.0
#: Largest relative spread of the interior pieces' lengths (all faces are w wide;
#: measured spread on generated photos: < 5%).
MAX_PIECE_CV = 0.25
#: An edge blur (Gaussian sigma) above this fraction of the crease length makes the
#: kinks unresolvable: the analysis refuses ("extreme blur").
MAX_BLUR_FRACTION = 0.01


@dataclass(frozen=True)
class PhotoOptions:
    """What is known about the photo (all optional).

    Attributes
    ----------
    N : int or None
        Number of transverse creases (vertices on the crease).
    w_mm, l_mm : float or None
        Face width and length, mm.
    px_per_mm : float or None
        Known scale in the focal plane.
    checkerboard : (cols, rows, square_mm) or None
        A board in the focal plane (inner corners).
    up : (2,) float
        Image direction from the free edges to the crease; (0, -1) is image up.
    polarity : {'auto', 'bright', 'dark'}
    segmentation : {'multi', 'otsu'}
        Segmentation method (:func:`photo.segment.segment_sheet`).
    """

    N: int | None = None
    w_mm: float | None = None
    l_mm: float | None = None
    px_per_mm: float | None = None
    checkerboard: tuple[int, int, float] | None = None
    up: tuple[float, float] = (0.0, -1.0)
    polarity: str = "auto"
    segmentation: str = "multi"


@dataclass(frozen=True)
class PhotoAnalysis:
    """Result of :func:`analyze_photo` (falsy with ``message`` on failure)."""

    success: bool
    message: str
    measurement: CreaseMeasurement | None = None
    trace: CreaseTrace | None = None
    sheet: SheetMask | None = None
    board: Checkerboard | None = None
    px_per_mm: float | None = None
    scale_source: str = "none"
    noise: float = math.nan
    profile: dict = field(default_factory=dict)
    warnings: tuple = ()
    timings: dict = field(default_factory=dict)

    def __bool__(self) -> bool:
        return bool(self.success)

    def to_dict(self) -> dict:
        """JSON keys of ``shared/CONVENTIONS.md`` (analyze-photo) and more."""
        m, tr = self.measurement, self.trace
        ppm = self.px_per_mm
        d = {
            "R_px": None, "R_mm": None, "px_per_mm": ppm, "scale_source": self.scale_source,
            "crease_px": None, "vertices_px": None, "turning_angles_deg": None,
            "kappa_discrete_per_mm": None, "arc_angle_deg": None, "fit_rms_px": None,
            "R_mm_ci95": None, "curvature_per_px": None, "curvature_per_mm": None,
            "curvature_per_mm_ci95": None, "R_vertex_px": None, "R_vertex_mm": None,
        }
        if m is not None and m.success:
            d.update(m.to_dict("px"))
            if ppm:
                mm = m.to_dict("mm", scale=1.0 / ppm)
                for k in ("R_mm", "R_mm_ci95", "curvature_per_mm", "curvature_per_mm_ci95",
                          "R_vertex_mm", "fit_rms_mm"):
                    d[k] = mm[k]
            d["crease_px"] = tr.points
            d["vertices_px"] = m.vertices_2d
            d["crease_ends_px"] = tr.ends
            d["crease_length_px"] = tr.length_px
            d["crease_length_mm"] = tr.length_px / ppm if ppm else None
            d["blur_px"] = tr.blur_px
            d["edge_contrast"] = tr.contrast
            d["noise_grey"] = self.noise
        d["curvature_profile"] = self.profile or None
        d["checkerboard"] = None if self.board is None else {
            "corners_px": self.board.corners, "px_per_mm": self.board.px_per_mm,
            "spacing_rel_std": self.board.spread}
        d["segmentation"] = None if self.sheet is None else {
            "polarity": self.sheet.polarity, "threshold": self.sheet.threshold,
            "edge_snr": self.sheet.edge_snr, "work_scale": self.sheet.scale}
        d["regime"] = None  # a side photo does not show facets or edge buckling reliably
        d["warnings"] = list(self.warnings)
        d["timings_s"] = self.timings
        return d


def analyze_photo(grey: np.ndarray, options: PhotoOptions = PhotoOptions()) -> PhotoAnalysis:
    """Measure the central crease of a folded accordion in a side photo.

    Parameters
    ----------
    grey : (H, W) float ndarray, 0..1
        Luminance, already undistorted if a camera model is known.
    options : PhotoOptions

    Returns
    -------
    PhotoAnalysis
        Falsy with a message that says why when no trustworthy crease is found (no
        sheet, noise only, two objects, extreme blur, crease cut by the frame).
    """
    t0 = time.perf_counter()
    tim = {}
    warn: list[str] = []
    board = None
    ppm = options.px_per_mm
    source = "given" if ppm else "none"
    exclude = None
    if options.checkerboard is not None:
        cols, rows, sq = options.checkerboard
        board = find_checkerboard(grey, cols, rows, sq)
        tim["checkerboard"] = time.perf_counter() - t0
        if board is None:
            return PhotoAnalysis(False, f"no {cols}x{rows} checkerboard (inner corners) found in the photo",
                                 timings=tim)
        exclude = board.mask
        if ppm is None:
            ppm, source = board.px_per_mm, "checkerboard"
        if board.spread > 0.02:
            warn.append(f"checkerboard square sizes vary by {100 * board.spread:.1f}%: the board is tilted "
                        "or out of the focal plane; its scale may be off")
    noise = noise_sigma(grey if grey.size <= 4e6 else grey[::2, ::2])
    sheet = segment_sheet(grey, method=options.segmentation, polarity=options.polarity, exclude=exclude)
    tim["segment"] = time.perf_counter() - t0
    if not sheet:
        return PhotoAnalysis(False, sheet.message, sheet=sheet, board=board, noise=noise, timings=tim)
    warn.extend(sheet.warnings)
    trace = trace_crease(grey, sheet.mask, sheet.scale, up=np.asarray(options.up, float), noise=noise)
    tim["crease"] = time.perf_counter() - t0
    if not trace:
        return PhotoAnalysis(False, trace.message, trace=trace, sheet=sheet, board=board, noise=noise,
                             timings=tim)
    if trace.blur_px > MAX_BLUR_FRACTION * trace.length_px:
        return PhotoAnalysis(False, f"extreme blur: the crease edge is spread over sigma = {trace.blur_px:.1f} px "
                             f"(> {100 * MAX_BLUR_FRACTION:.0f}% of the crease length); refocus",
                             trace=trace, sheet=sheet, board=board, noise=noise, timings=tim)
    N = options.N
    m = measure_crease(trace.points, N=N, w=options.w_mm, towards=trace.free_edge_dir, robust=None)
    tim["measure"] = time.perf_counter() - t0
    if not m:
        return PhotoAnalysis(False, m.message, trace=trace, sheet=sheet, board=board, noise=noise, timings=tim)
    warn.extend(m.warnings)
    if N is not None and m.segmentation is None:
        # the crease cannot hold N + 1 pieces (outside check, 2026-12-13: --N 1000 went on to
        # a pattern-length scale from that N, R_mm 7203 for ~100)
        why = next((w for w in m.warnings if w.startswith("no vertices detected")), "no vertices detected")
        return PhotoAnalysis(False, f"the crease cannot be split into N + 1 = {N + 1} straight pieces ({why}): "
                             "check N, or photograph the sheet larger", trace=trace, sheet=sheet, board=board,
                             noise=noise, timings=tim)
    if N is not None and m.segmentation is not None:
        seglen = np.linalg.norm(np.diff(m.segmentation.polyline, axis=0), axis=1)
        if seglen.min() < MIN_PIECE_PX:
            return PhotoAnalysis(False, f"the crease is too short in the image for {N} vertices (a piece of "
                                 f"{seglen.min():.1f} px < {MIN_PIECE_PX} px): photograph it larger",
                                 trace=trace, sheet=sheet, board=board, noise=noise, timings=tim)
        cv = float(np.std(seglen[1:-1]) / np.mean(seglen[1:-1])) if len(seglen) > 3 else 0.0
        if cv > MAX_PIECE_CV:
            return PhotoAnalysis(False, f"the {N + 1} straight pieces of the crease differ in length by "
                                 f"{100 * cv:.0f}% (rms), but the faces are all w wide: the crease found is "
                                 "not the whole central crease, or N is wrong", trace=trace, sheet=sheet,
                                 board=board, noise=noise, timings=tim)
    if ppm is None and N is not None and options.w_mm is not None:
        ppm, source = trace.length_px / ((N + 1) * options.w_mm), "pattern-length"
        warn.append("scale from the pattern's central-crease length (N+1) w measured along the crease (a few % "
                    "uncertain on noisy edges, not in R_mm_ci95; docs/photo.md)")
    if N is not None and m.segmentation is not None:
        th = np.abs(m.turning_angles)
        weak = th < 3 * m.turning_angle_std
        if weak.any():
            warn.append(f"{int(weak.sum())} of {N} turning angles are below 3 standard errors: "
                        "those vertices are not resolved")
    # Curvature profile: sliding window of 3 face widths (or 1/5 of the crease).
    L = trace.length_px
    win = 3 * L / (N + 1) if N else L / 5
    prof = curvature_profile(trace.points, win, towards=trace.free_edge_dir)
    profile = {
        "window_px": win,
        "s_px": prof["s"],
        "curvature_per_px": prof["curvature"],
        "curvature_per_px_ci95": prof["curvature_ci95"],
    }
    if ppm:
        profile["s_mm"] = np.asarray(prof["s"]) / ppm
        profile["curvature_per_mm"] = np.asarray(prof["curvature"]) * ppm
        profile["window_mm"] = win / ppm
    if m.segmentation is not None and len(m.turning_angles):
        seglen = np.linalg.norm(np.diff(m.segmentation.polyline, axis=0), axis=1)
        local = m.turning_angles / (0.5 * (seglen[:-1] + seglen[1:]))
        sv = np.cumsum(seglen)[:-1]
        profile["vertex_s_px"] = sv
        profile["vertex_curvature_per_px"] = local
        if options.w_mm:
            profile["vertex_curvature_per_mm"] = m.turning_angles / options.w_mm
    tim["total"] = time.perf_counter() - t0
    return PhotoAnalysis(True, "ok", m, trace, sheet, board, ppm, source, noise, profile, tuple(warn), tim)
