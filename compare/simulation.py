"""Running the simulator for a comparison (a thin adapter over :mod:`sim`)."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from accordion.pattern import Pattern

__all__ = ["SimShape", "run_simulation", "truth_state", "load_simulation", "curvature_of"]

log = logging.getLogger("creaselab.compare")


@dataclass(frozen=True)
class SimShape:
    """A converged simulation: its JSON summary and the whole sheet's mesh.

    Attributes
    ----------
    summary : dict
        As printed by ``simulate-accordion --json``.
    vertices : (n, 3) float ndarray or None, mm
    faces : (m, 3) int ndarray or None
    mean_curvature : (n,) float ndarray or None, 1/mm
    rest_vertices : (n, 3) float ndarray or None, mm
        The same vertices in the flat sheet (known for a simulation run here, not for one
        read from state.ply).
    """

    summary: dict
    vertices: np.ndarray | None = None
    faces: np.ndarray | None = None
    mean_curvature: np.ndarray | None = None
    rest_vertices: np.ndarray | None = None

    @property
    def crease(self) -> np.ndarray:
        """(k, 3) central crease, mm."""
        return np.asarray(self.summary["crease_points"], float)


def run_simulation(pattern: Pattern, resolution: str = "coarse", **kw) -> SimShape | None:
    """Simulate ``pattern``; None when the solver does not converge."""
    from sim.cli import summarize
    from sim.observables import full_sheet, mean_curvature
    from sim.simulate import simulate

    if kw.get("h_mm") is not None and resolution == "coarse":
        resolution = "medium"  # an element size means a graded shell mesh
    res = simulate(pattern, resolution, **kw)
    if not res.success:
        log.warning("simulation of psi0 = %.2f deg did not converge: %s", pattern.psi0_deg, res.message)
        return None
    x, X, faces, source = full_sheet(res)
    H = mean_curvature(x, X, faces, res.mesh.inside[source])
    return SimShape(summarize(res, resolution, "compare-accordion", kw.get("h_mm")), x, faces, H, X)


def truth_state(pattern: Pattern, resolution: str = "coarse", **kw) -> SimShape | None:
    """:func:`run_simulation` for a state used as generated ground truth (sample_data, the
    scans of simulated states in tests/scan and benchmarks/scan_*.py): Newton's linear solver
    is QDLDL, which every platform has, so the same state comes out everywhere; the default
    PARDISO exists on x86-64 only and its rounding, on sheets with several equilibria, can
    reach another one (N=9 l=100 w=14.3 at h = w/1.5: a scan whose crease met a facet ridge
    of QDLDL's state, tests/scan/test_state_scan.py, no longer met it, 2026-12-13)."""
    return run_simulation(pattern, resolution, linear_solver="qdldl", **kw)


def load_simulation(json_path, summary: dict) -> SimShape:
    """A simulate-accordion result, with its ``state.ply`` when it lies beside the JSON.

    Parameters
    ----------
    json_path : Path
    summary : dict
        The parsed JSON.
    """
    from pathlib import Path

    ply = Path(json_path).with_name("state.ply")
    if not ply.is_file():
        return SimShape(summary)
    try:
        import trimesh

        mesh = trimesh.load(ply, process=False, force="mesh")
        raw = mesh.metadata.get("_ply_raw", {}).get("vertex", {}).get("data")
        names = raw.keys() if isinstance(raw, dict) else (raw.dtype.names if raw is not None else ())
        H = (np.asarray(raw["mean_curvature"], float).ravel() if "mean_curvature" in names
             else np.zeros(len(mesh.vertices)))
        return SimShape(summary, np.asarray(mesh.vertices, float), np.asarray(mesh.faces, int), H)
    except (ValueError, KeyError, OSError, TypeError, AttributeError) as exc:
        log.warning("could not read %s (%s): no simulated shape in the report", ply, exc)
        return SimShape(summary)


def curvature_of(summary: dict) -> float:
    """Signed curvature 1/mm of a simulation summary (nan if unavailable)."""
    k = summary.get("curvature_per_mm")
    return float(k) if k is not None and math.isfinite(k) else math.nan
