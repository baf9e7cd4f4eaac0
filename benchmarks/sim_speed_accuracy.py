"""Speed and accuracy of the accordion simulator versus mesh resolution.

For a few geometries and resolutions: R, wall time, DOFs, Newton iterations (every solve,
escapes' discarded signs included) and the shares of time in Newton's sparse linear solver
and in the stability tests (saddle tests, mirror checks); a log-log chart of time against DOFs and of R against
element size.  Writes benchmarks/results/sim_speed_accuracy.csv and .png, and
sim_speed_accuracy.software.json: the code and library versions that made them.

    .venv/bin/python benchmarks/sim_speed_accuracy.py [--quick] [--timeout S]

Numbers depend on the machine (the committed ones: 2 shared cores); rerun before quoting.
"""

from __future__ import annotations

import argparse
import csv
import math
import time
from pathlib import Path

import numpy as np

from accordion.pattern import Pattern
from accordion.provenance import software
from accordion.results import write_json
from sim.observables import measure_R
from sim.simulate import simulate

OUT = Path(__file__).parent / "results"

GEOMETRIES = [
    dict(N=3, l=20.0, w=14.3),
    dict(N=5, l=20.0, w=10.0),
    dict(N=7, l=30.0, w=14.3),
]
# (label, resolution, h_mm as a multiple of w or None)
RESOLUTIONS = [("coarse", "coarse", None), ("h=w/1.5", None, 1 / 1.5), ("h=w/2.2", None, 1 / 2.2),
               ("medium", "medium", None), ("fine", "fine", None)]
# the speed targets: N=13 l=60 w=14.3 at coarse (< 1 s) and medium (< 30 s)
# medium twice: the default (the half model checked against the full one after every stage)
# and the strict half model (simulate-accordion --model half)
TARGET = (dict(N=13, l=60.0, w=14.3), [("coarse", "coarse", None), ("medium", "medium", None),
                                        ("medium strict-half", "medium", None)])


def run_one(geom, label, resolution, h_rel, timeout):
    p = Pattern(**geom)
    h_mm = None if h_rel is None else h_rel * p.w
    t0 = time.perf_counter()
    res = simulate(p, resolution or "medium", h_mm=h_mm, timeout=timeout, mirror_check="strict" not in label)
    wall = time.perf_counter() - t0
    R = measure_R(res)[0].R if res.success else math.nan
    h_eff = {"medium": p.w / 3.0, "fine": p.w / 6.0}.get(resolution or "", h_mm if h_mm is not None
                                                          else max(p.l, p.w))
    return {"N": p.N, "l_mm": p.l, "w_mm": p.w, "resolution": label, "h_max_mm": h_eff,
            "n_dofs": res.model.n_dofs, "converged": res.success, "R_mm": R, "wall_s": wall,
            "newton_iterations": res.newton_iterations, "solver_s": res.t_solve, "assembly_s": res.t_eval,
            "solver_share": res.t_solve / wall if wall > 0 else math.nan,
            "stability_s": res.t_stability, "stability_share": res.t_stability / wall if wall > 0 else math.nan,
            "model": "half" if res.model.is_half else "full",
            "symmetry_broken_at": (res.symmetry or {}).get("stage")}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="first geometry only")
    ap.add_argument("--timeout", type=float, default=400.0, help="per run, s")
    args = ap.parse_args()
    OUT.mkdir(exist_ok=True)
    write_json(OUT / "sim_speed_accuracy.software.json", software())
    rows = []
    cases = [(g, RESOLUTIONS) for g in (GEOMETRIES[:1] if args.quick else GEOMETRIES)]
    if not args.quick:
        cases.append(TARGET)
    for geom, resolutions in cases:
        for label, resolution, h_rel in resolutions:
            r = run_one(geom, label, resolution, h_rel, args.timeout)
            rows.append(r)
            print(", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in r.items()),
                  flush=True)
            with open(OUT / "sim_speed_accuracy.csv", "w", newline="") as fh:
                wr = csv.DictWriter(fh, fieldnames=list(rows[0]))
                wr.writeheader()
                wr.writerows(rows)
    _plot(rows)


def _plot(rows):
    from accordion.plots import figure

    fig = figure(figsize=(14, 4), dpi=110)
    ax1, ax2, ax3 = (fig.add_subplot(1, 3, i) for i in (1, 2, 3))
    for key in sorted({(r["N"], r["l_mm"], r["w_mm"]) for r in rows}):
        sel = [r for r in rows if (r["N"], r["l_mm"], r["w_mm"]) == key and r["converged"]]
        if not sel:
            continue
        lab = f"N={key[0]} l={key[1]:g} w={key[2]:g}"
        sel.sort(key=lambda r: r["n_dofs"])
        d = np.array([r["n_dofs"] for r in sel])
        t = np.array([r["wall_s"] for r in sel])
        ax1.loglog(d, t, "o-", label=lab)
        ax2.plot([r["h_max_mm"] / r["w_mm"] for r in sel], [r["R_mm"] for r in sel], "o-", label=lab)
        (line,) = ax3.semilogx(d, [100 * r["solver_share"] for r in sel], "o-", label=lab)
        ax3.semilogx(d, [100 * r["stability_share"] for r in sel], "s--", color=line.get_color())
    ax1.set_xlabel("free DOFs")
    ax1.set_ylabel("wall time (s)")
    ax1.set_title("time vs DOFs (2 shared cores)")
    ax1.legend(fontsize=7)
    ax2.set_xscale("log")
    from matplotlib.ticker import FixedLocator, NullFormatter, ScalarFormatter

    ax2.xaxis.set_major_locator(FixedLocator([0.1, 0.2, 0.5, 1.0, 2.0, 5.0]))
    ax2.xaxis.set_major_formatter(ScalarFormatter())
    ax2.xaxis.set_minor_formatter(NullFormatter())
    ax2.set_xlabel("largest element size / w (coarse: one cell per face)")
    ax2.set_ylabel("R (mm)")
    ax2.set_title("R vs resolution")
    ax3.set_xlabel("free DOFs")
    ax3.set_ylabel("share of wall time (%)")
    ax3.set_title("Newton's linear solver (solid), stability tests (dashed)")
    fig.tight_layout()
    fig.savefig(OUT / "sim_speed_accuracy.png")


if __name__ == "__main__":
    main()
