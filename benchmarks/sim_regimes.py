"""R, Psi_edge deviation and the shape-measured regime as l grows (paper Figs. 3-5 geometry).

    .venv/bin/python benchmarks/sim_regimes.py [--h-rel 0.67] [--timeout S] [--l 10 20 ...]

N = 13, w = 14.3 mm, t = 0.1 mm, Psi0 = 90 deg; writes benchmarks/results/sim_regimes.csv.
The regime comes from sim.regime (shape only); l/w is written beside it, never used.
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

from accordion.pattern import Pattern
from sim.cli import summarize
from sim.simulate import simulate

OUT = Path(__file__).parent / "results"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--h-rel", type=float, default=1 / 1.5, help="element size / w")
    ap.add_argument("--timeout", type=float, default=300.0)
    ap.add_argument("--l", type=float, nargs="+", default=[10, 20, 40, 60, 100, 150, 200])
    args = ap.parse_args()
    OUT.mkdir(exist_ok=True)
    rows = []
    for l in args.l:
        p = Pattern(N=13, l=l, w=14.3)
        t0 = time.perf_counter()
        res = simulate(p, h_mm=args.h_rel * p.w, timeout=args.timeout)
        row = {"l_mm": l, "l_over_w": l / p.w, "h_mm": args.h_rel * p.w, "n_dofs": res.model.n_dofs,
               "converged": res.success, "wall_s": time.perf_counter() - t0}
        if res.success:
            s = summarize(res, "h")
            ev = s["regime_evidence"]
            row.update({"R_mm": s["R_mm"], "regime": s["regime"],
                        "psi_edge_dev2_deg2": s["psi_edge_dev2_deg2"],
                        "twist_contrast": ev["twist_contrast"],
                        "edge_out_of_plane_max": max(ev["edge_out_of_plane"]),
                        "edge_asymmetry": ev["edge_asymmetry"]})
        rows.append(row)
        print(row, flush=True)
        keys = list(dict.fromkeys(k for r in sorted(rows, key=len, reverse=True) for k in r))
        with open(OUT / "sim_regimes.csv", "w", newline="") as fh:
            wr = csv.DictWriter(fh, fieldnames=keys)
            wr.writeheader()
            wr.writerows(rows)


if __name__ == "__main__":
    main()
