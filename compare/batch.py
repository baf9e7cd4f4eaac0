"""Batch comparison: a CSV of experiments -> one table and the paper's Fig. 2 from
the user's own data (R/l against l/w, experiments and simulations side by side)
and a phase diagram in the l-w plane with the measured regimes.

The CSV has a header with at least ``file, N, l_mm, w_mm`` (``t_mm`` optional).
``file`` is a photo or an analyze-* JSON, relative to the CSV's folder; a path that
leaves that folder (absolute, or through ``..``) is refused.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

from accordion.plots import figure

__all__ = ["read_batch", "resolve_inside", "fig2_png", "phase_png", "BATCH_KEYS"]

BATCH_KEYS = ["file", "N", "l_mm", "w_mm", "t_mm", "status", "R_exp_mm", "R_exp_lo_mm", "R_exp_hi_mm", "R_sim_mm",
              "R_ratio", "regime_exp", "regime_sim", "l_over_w", "R_exp_over_l", "R_sim_over_l", "error"]


def resolve_inside(base: Path, name: str) -> Path:
    """``base / name``, refusing names that escape ``base``.

    Raises
    ------
    ValueError
    """
    p = Path(name)
    if p.is_absolute():
        raise ValueError(f"{name!r}: absolute paths are not allowed in a batch file")
    full = (base / p).resolve()
    if base.resolve() not in full.parents and full != base.resolve():
        raise ValueError(f"{name!r} leaves the folder of the batch file")
    return full


def read_batch(path: Path) -> list[dict]:
    """Rows of a batch CSV, validated.

    Raises
    ------
    ValueError
        Missing columns, non-numeric pattern values, escaping paths.
    """
    text = Path(path).read_text()
    rows = list(csv.DictReader(io.StringIO(text)))
    if not rows:
        raise ValueError(f"{path}: no rows")
    need = {"file", "N", "l_mm", "w_mm"}
    missing = need - set(rows[0])
    if missing:
        raise ValueError(f"{path}: missing columns {sorted(missing)} (need file, N, l_mm, w_mm[, t_mm])")
    out = []
    for i, r in enumerate(rows, 2):
        try:
            item = {"file": resolve_inside(Path(path).parent, r["file"].strip()), "name": r["file"].strip(),
                    "N": int(r["N"]), "l_mm": float(r["l_mm"]), "w_mm": float(r["w_mm"]),
                    "t_mm": float(r["t_mm"]) if r.get("t_mm") not in (None, "") else 0.1}
        except (ValueError, TypeError) as exc:
            raise ValueError(f"{path}:{i}: {exc}") from None
        out.append(item)
    return out


def _valid(v):
    return v is not None and isinstance(v, (int, float)) and math.isfinite(v)


def fig2_png(rows: list[dict]) -> bytes:
    """R/l against l/w, log-log; experiments as crosses, simulations as dots, by N."""
    fig = figure(figsize=(6.4, 4.6), dpi=110)
    ax = fig.add_subplot(111)
    Ns = sorted({r["N"] for r in rows})
    cmap = {n: f"C{i % 10}" for i, n in enumerate(Ns)}
    for r in rows:
        x = r.get("l_over_w")
        if _valid(x) and _valid(r.get("R_exp_over_l")):
            ax.plot(x, r["R_exp_over_l"], "x", color=cmap[r["N"]], ms=8)
        if _valid(x) and _valid(r.get("R_sim_over_l")):
            ax.plot(x, r["R_sim_over_l"], "o", color=cmap[r["N"]], ms=6, mfc="none")
    for n in Ns:
        ax.plot([], [], "s", color=cmap[n], label=f"N = {n}")
    ax.plot([], [], "kx", label="experiment")
    ax.plot([], [], "ko", mfc="none", label="simulation")
    if any(_valid(r.get("R_exp_over_l")) or _valid(r.get("R_sim_over_l")) for r in rows):
        ax.set_xscale("log")
        ax.set_yscale("log")
    else:
        ax.text(0.5, 0.5, "no experiment could be measured", ha="center", transform=ax.transAxes)
    ax.set_xlabel("l / w")
    ax.set_ylabel("R / l")
    ax.set_title("R/l against l/w (the paper's Fig. 2, from these experiments)", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()


def phase_png(rows: list[dict]) -> bytes:
    """The l-w plane with the measured regimes; the paper's l = 1.5 w and l = 9 w are
    drawn for reference only (they never decide a regime here)."""
    fig = figure(figsize=(6.0, 4.6), dpi=110)
    ax = fig.add_subplot(111)
    marks = {"I": ("o", "tab:blue"), "II": ("s", "tab:orange"), "III": ("^", "tab:red"), None: ("x", "0.5")}
    for lab, src in (("experiment", "regime_exp"), ("simulation", "regime_sim")):
        for r in rows:
            m, c = marks.get(r.get(src), marks[None])
            ax.plot(r["w_mm"], r["l_mm"], m, color=c, mfc=c if lab == "experiment" else "none", ms=7)
    w = np.array([min(r["w_mm"] for r in rows) * 0.8, max(r["w_mm"] for r in rows) * 1.2])
    ax.plot(w, 1.5 * w, "k:", lw=1, label="l = 1.5 w (paper)")
    ax.plot(w, 9 * w, "k--", lw=1, label="l = 9 w (paper)")
    for k, (m, c) in marks.items():
        ax.plot([], [], m, color=c, label=f"regime {k if k else 'not measurable'}")
    ax.set_xlabel("w (mm)")
    ax.set_ylabel("l (mm)")
    ax.set_title("measured regimes (filled: experiment, open: simulation)", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()
