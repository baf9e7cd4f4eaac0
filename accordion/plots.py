"""Pictures shared by the pipelines (matplotlib, headless Agg backend)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["figure", "plot_crease_fit", "circle_points"]


def figure(*args, **kwargs):
    """A matplotlib Figure bound to the Agg canvas (no display, thread-safe)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(*args, **kwargs)
    FigureCanvasAgg(fig)
    return fig


def circle_points(fit, points: np.ndarray, n: int = 400, margin: float = 0.05) -> np.ndarray:
    """Points of a fitted circle over the angular range of ``points`` (plus a margin).

    Parameters
    ----------
    fit : CircleFit
    points : (m, 2) float ndarray
    n : int

    Returns
    -------
    (n, 2) float ndarray
    """
    t = np.array([-fit.normal[1], fit.normal[0]])
    X = np.asarray(points, dtype=float) - fit.mid
    k = fit.k
    # Arc length from the mid point, sigma = atan2(k s, 1 - k h) / k (exact on the circle).
    if abs(k) > 0:
        sig = np.arctan2(k * (X @ t), 1.0 - k * (X @ fit.normal)) / k
    else:
        sig = X @ t
    lo, hi = float(sig.min()), float(sig.max())
    if abs(k) > 0 and fit.arc_angle_deg > 180:
        lo, hi = -math.pi / abs(k), math.pi / abs(k)
        pad = 0.0
    else:
        pad = margin * (hi - lo)
    ss = np.linspace(lo - pad, hi + pad, n)
    if abs(k) * (hi - lo) < 1e-9:
        return fit.mid + np.outer(ss, t)
    return fit.mid + np.outer(np.sin(k * ss) / k, t) + np.outer((1 - np.cos(k * ss)) / k, fit.normal)


def plot_crease_fit(m, path, unit: str = "mm", title: str = "") -> None:
    """Points, fitted circle and vertices of a CreaseMeasurement, in its plane frame."""
    fig = figure(figsize=(6.4, 4.0), dpi=120)
    ax = fig.add_subplot(111)
    U = m.points_2d
    ax.plot(U[:, 0], U[:, 1], ".", ms=2, color="0.4", label="crease points")
    if m.success:
        C = circle_points(m.fit, U)
        ax.plot(C[:, 0], C[:, 1], "-", color="tab:red", lw=1.2,
                label=f"best-fit circle R = {m.R:.4g} {unit}" if math.isfinite(m.R) else "best-fit line")
    if m.segmentation is not None and len(m.vertices_2d):
        V = m.vertices_2d
        ax.plot(V[:, 0], V[:, 1], "o", mfc="none", color="tab:blue", label=f"{len(V)} vertices")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(f"u ({unit})")
    ax.set_ylabel(f"v ({unit})")
    ax.legend(loc="best", fontsize=8)
    if title:
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
