"""R under refinement of the elements at the creases, with and without holes at the vertices.

    .venv/bin/python benchmarks/sim_convergence.py [--h-min 0.6 0.3 0.15 0.1 0.07] [--t-mm 0.1] [--sequenced]

N = 3, l = 12, w = 10 mm, h_max = w/3, half model; writes
benchmarks/results/sim_convergence.csv (t = 0.1 mm) or sim_convergence_t<t>.csv.
``--sequenced``: with holes only, every level after the first started from the one before
(mesh sequencing, ``simulate(start=)``, as ``--holes --resolution auto`` does), beside the
protocol from flat on the same meshes; writes ..._sequenced.csv.
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

from accordion.pattern import Pattern
from sim.observables import measure_R
from sim.simulate import simulate

OUT = Path(__file__).parent / "results"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--h-min", type=float, nargs="+", default=[0.6, 0.3, 0.15, 0.1, 0.07])
    ap.add_argument("--t-mm", type=float, default=0.1,
                    help="sheet thickness (S0 = 3 t, holes sqrt(2) S0); results go to "
                         "sim_convergence_t<t>.csv unless 0.1")
    ap.add_argument("--sequenced", action="store_true",
                    help="holes only: each level from the one before, beside the protocol from flat")
    args = ap.parse_args()
    p = Pattern(N=3, l=12.0, w=10.0, t=args.t_mm)
    name = "sim_convergence.csv" if args.t_mm == 0.1 else f"sim_convergence_t{args.t_mm:g}.csv"
    runs = [(False, False), (True, False)]
    if args.sequenced:
        name = name.replace(".csv", "_sequenced.csv")
        runs = [(True, False), (True, True)]
    OUT.mkdir(exist_ok=True)
    rows = []
    for holes, sequenced in runs:
        prev = None
        for h_min in args.h_min:
            t0 = time.perf_counter()
            res = simulate(p, half=True, holes=holes, sizes=(h_min, p.w / 3), mirror_check=False, timeout=600,
                           start=prev if sequenced else None)
            prev = res if res.success else None
            row = {"holes": holes, "h_min_mm": h_min, "h_max_mm": p.w / 3, "n_dofs": res.model.n_dofs,
                   "converged": res.success, "R_mm": measure_R(res)[0].R if res.success else None,
                   "wall_s": time.perf_counter() - t0, "newton_iterations": res.newton_iterations}
            if args.sequenced:
                row.update({"sequenced": bool(res.start and not res.start["fallback"]),
                            "energy_Nmm": res.energy["total"] if res.success else None})
            rows.append(row)
            print(row, flush=True)
            with open(OUT / name, "w", newline="") as fh:
                wr = csv.DictWriter(fh, fieldnames=list(row))
                wr.writeheader()
                wr.writerows(rows)


if __name__ == "__main__":
    main()
