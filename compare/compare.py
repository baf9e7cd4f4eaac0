"""Experiment against simulation: R, curvature, regime, alignment, effective Psi0."""

from __future__ import annotations

import math

import numpy as np

from .align import align_curves

__all__ = ["compare_numbers", "align_photo"]


def _ratio(a, b):
    if a is None or b is None or not (math.isfinite(a) and math.isfinite(b)) or b == 0:
        return None
    return a / b


def _evidence(result: dict, key: str):
    ev = result.get("regime_evidence")
    return ev.get(key) if isinstance(ev, dict) else None


def _max_or_none(values):
    vals = [v for v in values or [] if v is not None]
    return max(vals) if vals else None


def compare_numbers(exp: dict, sim: dict) -> dict:
    """The discrepancy keys of ``compare-accordion`` from two JSON results.

    Parameters
    ----------
    exp : dict
        analyze-photo or analyze-scan JSON (``R_mm``, ``R_mm_ci95``, ``curvature_per_mm``,
        ``regime``, ``regime_evidence``).
    sim : dict
        simulate-accordion JSON.
    """
    R_exp, R_sim = exp.get("R_mm"), sim.get("R_mm")
    k_exp, k_sim = exp.get("curvature_per_mm"), sim.get("curvature_per_mm")
    ci = exp.get("R_mm_ci95")
    return {
        "R_exp_mm": R_exp,
        "R_exp_mm_ci95": ci,
        "R_sim_mm": R_sim,
        "R_sim_mm_ci95": sim.get("R_mm_ci95"),
        "R_ratio": _ratio(R_exp, R_sim),
        "R_ratio_ci95": None if not ci or ci[0] is None or R_sim is None else
        [ci[0] / R_sim, None if ci[1] is None else ci[1] / R_sim],
        "curvature_exp_per_mm": k_exp,
        "curvature_exp_per_mm_ci95": exp.get("curvature_per_mm_ci95"),
        "curvature_sim_per_mm": k_sim,
        "curvature_difference_per_mm": None if k_exp is None or k_sim is None else k_exp - k_sim,
        "regime_exp": exp.get("regime"),
        "regime_sim": sim.get("regime"),
        "regimes_agree": None if exp.get("regime") is None or sim.get("regime") is None
        else exp.get("regime") == sim.get("regime"),
        # the numbers each regime was decided on (accordion.regime: faceting above a twist
        # contrast of 2, buckling above a free-edge out-of-plane of 0.02)
        "twist_contrast_exp": _evidence(exp, "twist_contrast"),
        "twist_contrast_exp_ci95": _evidence(exp, "twist_contrast_ci95"),
        "twist_contrast_sim": _evidence(sim, "twist_contrast"),
        "edge_out_of_plane_exp": _max_or_none(_evidence(exp, "edge_out_of_plane")),
        "edge_out_of_plane_sim": _max_or_none(_evidence(sim, "edge_out_of_plane")),
        "kappa_discrete_exp_per_mm": exp.get("kappa_discrete_per_mm"),
        "kappa_discrete_sim_per_mm": sim.get("kappa_discrete_per_mm"),
        "R_vertex_exp_mm": exp.get("R_vertex_mm"),
        "R_vertex_sim_mm": sim.get("R_vertex_mm"),
    }


def align_photo(exp: dict, sim_crease: np.ndarray, similarity: bool = False) -> dict:
    """Project the simulated crease on its plane and Procrustes-align it to the photo's.

    The photo's crease is taken to mm with its scale; the alignment is rigid (the
    shapes are compared at their true sizes) unless ``similarity``.

    Returns
    -------
    dict
        ``crease_alignment``: scale (1 when rigid), rms (mm and px), arc length and
        residual along the crease (mm), and both curves in photo px for overlays.
    """
    ppm = float(exp["px_per_mm"])
    P = np.asarray(exp["crease_px"], float) / ppm
    al = align_curves(sim_crease, P, scale=similarity)
    return {
        "transform": "similarity" if similarity else "rigid",
        "scale": al.transform.s,
        "rms_mm": al.rms,
        "rms_px": al.rms * ppm,
        "s_mm": al.s.tolist(),
        "residual_mm": al.residual.tolist(),
        "sim_aligned_px": (al.sim_aligned * ppm).tolist(),
        "exp_resampled_px": (al.exp_resampled * ppm).tolist(),
    }
