"""Pictures and the HTML report of a comparison (rendered from the result dict)."""

from __future__ import annotations

import io
import math

import numpy as np

from accordion.plots import figure

from .report import embed_png, numbers_table, render_report

__all__ = ["write_report", "NUMBER_ROWS"]

NUMBER_ROWS = [
    ("R, experiment (mm)", "R_exp_mm"), ("R 95% interval, experiment (mm)", "R_exp_mm_ci95"),
    ("R, simulation (mm)", "R_sim_mm"), ("R 95% interval, simulation (mm)", "R_sim_mm_ci95"),
    ("R_exp / R_sim", "R_ratio"), ("R_exp / R_sim, 95% interval", "R_ratio_ci95"),
    ("curvature, experiment (1/mm)", "curvature_exp_per_mm"),
    ("curvature 95% interval, experiment (1/mm)", "curvature_exp_per_mm_ci95"),
    ("curvature, simulation (1/mm)", "curvature_sim_per_mm"),
    ("curvature difference exp - sim (1/mm)", "curvature_difference_per_mm"),
    ("Eq. 1 kappa, experiment (1/mm)", "kappa_discrete_exp_per_mm"),
    ("Eq. 1 kappa, simulation (1/mm)", "kappa_discrete_sim_per_mm"),
    ("R_vertex, experiment (mm)", "R_vertex_exp_mm"), ("R_vertex, simulation (mm)", "R_vertex_sim_mm"),
    ("regime, experiment", "regime_exp"), ("regime, simulation", "regime_sim"),
    ("regimes agree", "regimes_agree"),
    ("twist contrast, experiment (II above 2)", "twist_contrast_exp"),
    ("twist contrast 95% interval, experiment", "twist_contrast_exp_ci95"),
    ("twist contrast, simulation", "twist_contrast_sim"),
    ("free-edge tips out of plane / (N+1) w, experiment (III above 0.02)", "edge_out_of_plane_exp"),
    ("free-edge tips out of plane / (N+1) w, simulation", "edge_out_of_plane_sim"),
    ("effective rest angle (deg)", "psi0_eff_deg"), ("effective rest angle 95% interval (deg)",
                                                     "psi0_eff_ci95_deg"),
    ("regime, simulation at the effective rest angle", "regime_sim_at_psi0_eff"),
    ("  (simulated at Psi0, deg)", "regime_sim_at_psi0_eff_from_deg"),
    ("regimes agree at the effective rest angle", "regimes_agree_at_psi0_eff"),
    ("scan alignment rms (mm)", "alignment_rms_mm"),
]


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()


def _photo_overlay(analysis, result) -> bytes | None:
    import cv2

    from photo.overlay import MAX_OVERLAY_SIDE, overlay_image

    res, grey = analysis
    img = overlay_image(grey, res)
    al = result.get("crease_alignment")
    if al:
        H, W = grey.shape
        s = min(1.0, MAX_OVERLAY_SIDE / max(H, W))
        P = np.round(np.asarray(al["sim_aligned_px"]) * s * 16).astype(np.int32).reshape(-1, 1, 2)
        cv2.polylines(img, [P], False, (0, 165, 255), max(1, round(max(img.shape[:2]) / 600)), cv2.LINE_AA,
                      shift=4)
    ok, buf = cv2.imencode(".png", img)
    return buf.tobytes() if ok else None


def _alignment_plot(result) -> bytes | None:
    al = result.get("crease_alignment")
    if not al:
        return None
    fig = figure(figsize=(6.4, 3.2), dpi=110)
    ax = fig.add_subplot(111)
    if al.get("s_mm") is not None:
        ax.plot(al["s_mm"], al["residual_mm"], "-", color="tab:orange")
        ax.set_xlabel("arc length along the photographed crease (mm)")
        ax.set_ylabel("experiment - simulation (mm)")
    ax.axhline(0, color="k", lw=0.6)
    ax.set_title(f"crease after 2D Procrustes: rms {_f(al.get('rms_mm'))} mm ({al['rms_px']:.2f} px)",
                 fontsize=9)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return _png(fig)


def _psi0_plot(result) -> bytes | None:
    fit = result.get("psi0_fit")
    if not fit or not fit.get("evaluations"):
        return None
    ev = sorted((p, k) for p, k in fit["evaluations"] if k is not None and math.isfinite(k))
    fig = figure(figsize=(6.4, 3.4), dpi=110)
    ax = fig.add_subplot(111)
    ax.plot([p for p, _ in ev], [k for _, k in ev], "o-", label=f"simulations ({fit['resolution']})")
    k = result.get("curvature_exp_per_mm")
    ci = result.get("curvature_exp_per_mm_ci95")
    if k is not None:
        ax.axhline(k, color="tab:red", label="measured curvature")
        if ci and None not in ci:
            ax.axhspan(ci[0], ci[1], color="tab:red", alpha=0.15)
    if result.get("psi0_eff_deg") is not None:
        ax.axvline(result["psi0_eff_deg"], color="k", ls="--", label=f"Psi0_eff = {result['psi0_eff_deg']:.2f} deg")
    ax.set_xlabel("rest angle Psi0 (deg)")
    ax.set_ylabel("curvature 1/R (1/mm)")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return _png(fig)


def _sim_shape(sim) -> bytes | None:
    if sim.vertices is None:
        return None
    import tempfile
    from pathlib import Path

    from sim.export import write_shape_png

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "shape.png"
        write_shape_png(p, sim.vertices, sim.faces, sim.mean_curvature, "simulation (mean curvature)")
        return p.read_bytes()


def _f(v):
    return "null" if v is None else f"{v:.4g}"


def _deviation_map(deviation) -> bytes | None:
    if deviation is None:
        return None
    P, d = deviation
    ok = np.isfinite(d) & np.all(np.isfinite(P), axis=1)
    P, d = P[ok], d[ok]
    if len(P) > 60000:
        sel = np.random.default_rng(0).choice(len(P), 60000, replace=False)
        P, d = P[sel], d[sel]
    fig = figure(figsize=(6.4, 4.8), dpi=110)
    ax = fig.add_subplot(111, projection="3d")
    vmax = float(np.percentile(d, 98)) if len(d) else 1.0
    sc = ax.scatter(P[:, 0], P[:, 1], P[:, 2], c=d, s=0.5, cmap="viridis", vmin=0, vmax=vmax)
    fig.colorbar(sc, ax=ax, shrink=0.7, label="distance to the simulated surface (mm)")
    ax.set_title("scan: deviation from the registered simulation", fontsize=9)
    fig.tight_layout()
    return _png(fig)


#: Every file write_report may write (compare-accordion checks them before its work).
REPORT_FILES = ("report.html", "result.json", "overlay.png", "sim_shape.png", "alignment.png", "deviation.png",
                "psi0_fit.png")


def write_report(out, result: dict, exp: dict, sim, analysis, deviation=None) -> None:
    """Write report.html, result.json and the pictures into the --out folder."""
    pics = []
    for caption, data, name in (
        ("photo: crease (green), fit (magenta), simulation aligned (orange)",
         _photo_overlay(analysis, result) if analysis is not None else None, "overlay.png"),
        ("simulated shape coloured by mean curvature", _sim_shape(sim), "sim_shape.png"),
        ("crease residual after alignment", _alignment_plot(result), "alignment.png"),
        ("scan deviation map", _deviation_map(deviation), "deviation.png"),
        ("effective rest angle", _psi0_plot(result), "psi0_fit.png"),
    ):
        if data is not None:
            out.write_bytes(name, data)
            pics.append((caption, embed_png(data)))
    sections = [
        ("Numbers (all also in result.json)", numbers_table(result, NUMBER_ROWS)),
        ("Pattern", numbers_table(result["pattern"], [(k, k) for k in result["pattern"]])),
        ("Notes", "<p class='note'>R is the radius of the best-fit circle (orthogonal least squares) of the "
                  "central crease projected on its best plane; intervals are 95%. The simulation is creaselab's "
                  f"own shell model at resolution <code>{result.get('simulation_resolution')}</code>; the "
                  "effective rest angle is the Psi0 for which the simulated curvature equals the measured one."
                  "</p>"),
    ]
    html = render_report(f"creaselab comparison: {result['experiment']}", sections, pics)
    out.write_text("report.html", html)
    out.write_result("result.json", result)
