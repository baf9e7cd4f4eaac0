"""Pictures of a photo analysis: the overlay and the curvature profile."""

from __future__ import annotations

import math

import cv2
import numpy as np

from accordion.plots import circle_points, figure

__all__ = ["overlay_image", "plot_profile", "MAX_OVERLAY_SIDE"]

#: Overlays are written at most this many px on their longer side.
MAX_OVERLAY_SIDE = 2400


def overlay_image(grey: np.ndarray, analysis) -> np.ndarray:
    """The photo with the crease, vertices, fitted circle and R drawn on it.

    Parameters
    ----------
    grey : (H, W) float ndarray, 0..1
    analysis : PhotoAnalysis

    Returns
    -------
    (h, w, 3) uint8 ndarray, BGR (downscaled to ``MAX_OVERLAY_SIDE``)
    """
    H, W = grey.shape
    s = min(1.0, MAX_OVERLAY_SIDE / max(H, W))
    g = cv2.resize(grey, (round(W * s), round(H * s)), interpolation=cv2.INTER_AREA) if s < 1 else grey
    img = cv2.cvtColor(np.clip(g * 255, 0, 255).astype(np.uint8), cv2.COLOR_GRAY2BGR)
    th = max(1, round(max(img.shape[:2]) / 800))
    sh = 4

    def pts(P):
        return np.round(np.asarray(P) * s * (1 << sh)).astype(np.int32).reshape(-1, 1, 2)

    tr, m = analysis.trace, analysis.measurement
    if analysis.board is not None:
        for c in analysis.board.corners:
            cv2.circle(img, tuple(np.round(c * s).astype(int)), 2 * th, (255, 160, 0), -1)
    if tr is not None and tr.success:
        cv2.polylines(img, [pts(tr.points)], False, (0, 220, 0), th, cv2.LINE_AA, shift=sh)
    if m is not None and m.success:
        if not m.zigzag:  # a zig-zag crease has no circle to draw
            C = circle_points(m.fit, m.points_2d, margin=0.25)
            cv2.polylines(img, [pts(C)], False, (220, 0, 220), th, cv2.LINE_AA, shift=sh)
        for v in m.vertices_2d:
            cv2.circle(img, tuple(np.round(v * s).astype(int)), 4 * th, (0, 0, 255), th, cv2.LINE_AA)
        if m.zigzag:
            txt = "zig-zag crease: no R"
        elif math.isfinite(m.R):
            txt = f"R = {m.R:.1f} px"
            if analysis.px_per_mm:
                lo, hi = m.R_ci95
                hi_s = f"{hi / analysis.px_per_mm:.1f}" if math.isfinite(hi) else "inf"
                txt += f" = {m.R / analysis.px_per_mm:.2f} mm [{lo / analysis.px_per_mm:.2f}, {hi_s}]"
        else:
            txt = "straight: curvature ~ 0"
        scale_font = max(0.6, img.shape[1] / 1600)
        cv2.putText(img, txt, (20, int(40 * scale_font)), cv2.FONT_HERSHEY_SIMPLEX, scale_font, (0, 0, 0),
                    4 * th, cv2.LINE_AA)
        cv2.putText(img, txt, (20, int(40 * scale_font)), cv2.FONT_HERSHEY_SIMPLEX, scale_font,
                    (255, 255, 255), th, cv2.LINE_AA)
    return img


def plot_profile(analysis, path) -> None:
    """Curvature along the crease (sliding window) and per vertex."""
    p = analysis.profile
    mm = "curvature_per_mm" in p
    fig = figure(figsize=(6.4, 3.6), dpi=120)
    ax = fig.add_subplot(111)
    s = np.asarray(p["s_mm"] if mm else p["s_px"])
    k = np.asarray(p["curvature_per_mm"] if mm else p["curvature_per_px"])
    ci = np.asarray(p["curvature_per_px_ci95"]) * (analysis.px_per_mm if mm else 1.0)
    ax.plot(s, k, "-", color="tab:red", label=f"sliding window ({p['window_mm' if mm else 'window_px']:.3g} "
            f"{'mm' if mm else 'px'})")
    if ci.size:
        ax.fill_between(s, ci[:, 0], ci[:, 1], color="tab:red", alpha=0.2, label="95% interval")
    if "vertex_s_px" in p:
        vs = np.asarray(p["vertex_s_px"]) / (analysis.px_per_mm if mm else 1.0)
        vk = np.asarray(p["vertex_curvature_per_px"]) * (analysis.px_per_mm if mm else 1.0)
        ax.plot(vs, vk, "o", color="tab:blue", ms=4, label="per vertex: dtheta / segment")
    m = analysis.measurement
    if m is not None and m.success:
        kk = m.curvature * (analysis.px_per_mm if mm else 1.0)
        ax.axhline(kk, color="k", lw=0.8, ls="--", label="1/R (whole crease)")
    ax.set_xlabel(f"arc length along the crease ({'mm' if mm else 'px'})")
    ax.set_ylabel(f"curvature (1/{'mm' if mm else 'px'})")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
