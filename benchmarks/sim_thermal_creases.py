"""Does the paper's way of folding (creases heated on one side, so that they also stretch or
shrink along their length) explain what our hinge creases do not reproduce?

    .venv/bin/python benchmarks/sim_thermal_creases.py [--h-rel 0.67] [--jobs 2] [--timeout S]

N = 13, w = 14.3 mm, Psi0 = 90 deg, the half model as in the paper (``--model half``: the
mirror check is off so that both crease models fold the same model): R, the regime and its
evidence, and the mean (Psi_edge - Psi0)^2 against l (Figs. 3, 5b) and against t at
l = 42.9 mm (the supplementary's thickness test), each with the plain hinge creases
(crease_strain 0) and with ``--thermal-creases`` (sim/crease_bars.py: +-9.35% along mountain
/ valley creases at full fold).  Writes benchmarks/results/sim_thermal_creases.csv and .md.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

OUT = Path(__file__).parent / "results"
L_VALUES = (20.0, 40.0, 60.0, 100.0, 150.0, 200.0)
T_VALUES = (0.02, 0.05, 0.1, 0.2)
L_THICKNESS = 42.9


def _run(job):
    import numba

    numba.set_num_threads(1)
    from accordion.pattern import Pattern
    from sim.cli import summarize
    from sim.crease_bars import thermal_crease_strain
    from sim.simulate import simulate

    series, l, t, thermal, h_rel, timeout = job
    p = Pattern(N=13, l=l, w=14.3, t=t)
    eps = thermal_crease_strain(p.psi0, p.t, p.S0) if thermal else 0.0
    t0 = time.perf_counter()
    res = simulate(p, h_mm=h_rel * p.w, half=True, mirror_check=False, timeout=timeout, crease_strain=eps)
    row = {"series": series, "l_mm": l, "t_mm": t, "crease_strain": eps, "h_mm": h_rel * p.w,
           "n_dofs": res.model.n_dofs, "converged": res.success, "newton_iterations": res.newton_iterations,
           "wall_s": round(time.perf_counter() - t0, 1)}
    if res.success:
        s = summarize(res, "h")
        ev = s["regime_evidence"]
        row.update({"R_mm": s["R_mm"], "regime": s["regime"], "psi_edge_dev2_deg2": s["psi_edge_dev2_deg2"],
                    "twist_contrast": ev["twist_contrast"], "edge_out_of_plane_max": max(ev["edge_out_of_plane"]),
                    "edge_asymmetry": ev["edge_asymmetry"],
                    "energy_total_J": s["energy"]["total"],
                    "energy_crease_stretch_J": s["energy"].get("crease_stretch", 0.0)})
    print(row, file=sys.stderr, flush=True)
    return row


def _fmt(v, nd=3):
    if v is None or v == "":
        return "-"
    return f"{v:.{nd}g}" if isinstance(v, float) else str(v)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--h-rel", type=float, default=1 / 1.5, help="element size / w")
    ap.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1))
    ap.add_argument("--timeout", type=float, default=900.0)
    args = ap.parse_args()
    jobs = [("l", l, 0.1, th, args.h_rel, args.timeout) for l in L_VALUES for th in (False, True)]
    jobs += [("t", L_THICKNESS, t, th, args.h_rel, args.timeout) for t in T_VALUES for th in (False, True)]
    # the longest first, so that two workers finish together
    jobs.sort(key=lambda j: -j[1] / j[2] ** 0.5)
    with ProcessPoolExecutor(args.jobs, mp_context=get_context("forkserver")) as pool:
        rows = list(pool.map(_run, jobs))
    rows.sort(key=lambda r: (r["series"], r["l_mm"], r["t_mm"], r["crease_strain"]))
    OUT.mkdir(exist_ok=True)
    keys = list(dict.fromkeys(k for r in rows for k in r))
    with open(OUT / "sim_thermal_creases.csv", "w", newline="") as fh:
        wr = csv.DictWriter(fh, fieldnames=keys)
        wr.writeheader()
        wr.writerows(rows)
    lines = ["# Hinge creases against the paper's thermally folded creases",
             "",
             f"N = 13, w = 14.3 mm, Psi0 = 90 deg, half model, h = {args.h_rel:.3g} w "
             "(`benchmarks/sim_thermal_creases.py`).  `eps` = strain along a mountain crease at full "
             "fold (valleys the opposite); 0 = hinge creases only.", "",
             "| l (mm) | t (mm) | eps | R (mm) | regime | (Psi_edge - Psi0)^2 (deg^2) | twist contrast | "
             "edge out-of-plane | edge asymmetry | stretch / total energy | Newton its | s |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        share = (r["energy_crease_stretch_J"] / r["energy_total_J"]) if r.get("energy_total_J") else None
        lines.append("| " + " | ".join(_fmt(v) for v in (
            r["l_mm"], r["t_mm"], r["crease_strain"], r.get("R_mm"), r.get("regime") or "-",
            r.get("psi_edge_dev2_deg2"), r.get("twist_contrast"), r.get("edge_out_of_plane_max"),
            r.get("edge_asymmetry"), share, r["newton_iterations"], r["wall_s"])) + " |")
    (OUT / "sim_thermal_creases.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
