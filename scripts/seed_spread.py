"""The path's share of R: a sweep's records over imperfection seeds, per length.

    .venv/bin/python scripts/seed_spread.py docs/figures/seeds.sqlite 6.5

For the records of element size H_MM (mm): per l, R of every seed, the spread (max - min
over the lowest-energy R), the lowest-energy R and its seed, the regimes and twist
contrasts (a markdown table, as in docs/reproduction.md "The path's share measured"); then
the exponent b of R ~ l^b by least squares in log-log, per seed and through the
lowest-energy R of each length, over all lengths and without the shortest.
"""

from __future__ import annotations

import argparse
import collections
import sqlite3

import numpy as np

from sim.sweep import records


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("db")
    ap.add_argument("h_mm", type=float)
    args = ap.parse_args(argv)
    by = collections.defaultdict(dict)  # l -> seed -> (R, E, regime, twist contrast)
    for r in records(sqlite3.connect(args.db), "ok"):
        p, res = r["params"], r["result"]
        if p["h_mm"] is None or abs(p["h_mm"] - args.h_mm) > 1e-6 or res.get("R_mm") is None:
            continue
        ev = res.get("regime_evidence") or {}
        by[p["l_mm"]][p["seed"]] = (res["R_mm"], res["energy"]["total"], res.get("regime"), ev.get("twist_contrast"))
    print("| l, mm | R over the seeds, mm | spread | lowest energy: R (seed) | regime over seeds |")
    print("|---|---|---|---|---|")
    lowest = {}
    for l in sorted(by):
        runs = by[l]
        seed = min(runs, key=lambda s: runs[s][1])
        lowest[l] = runs[seed][0]
        Rs = [runs[s][0] for s in sorted(runs)]
        tc = [runs[s][3] for s in runs if runs[s][3] is not None]
        print(f"| {l:g} | {', '.join(f'{R:.2f}' for R in Rs)} | {(max(Rs) - min(Rs)) / lowest[l]:.1%} | "
              f"{lowest[l]:.2f} ({seed}) | {', '.join(str(runs[s][2]) for s in sorted(runs))}"
              + (f" ({min(tc):.2f}-{max(tc):.2f})" if tc else "") + " |")
    ls = sorted(by)
    seeds = sorted(set.intersection(*(set(by[l]) for l in ls))) if ls else []
    for first in ls[:2]:
        use = [l for l in ls if l >= first]
        if len(use) < 2:
            continue

        def exponent(Rs, use=use):
            return float(np.polyfit(np.log(use), np.log(Rs), 1)[0])

        per_seed = [exponent([by[l][s][0] for l in use]) for s in seeds]
        print(f"l >= {first:g}: exponent per seed {', '.join(f'{b:.3f}' for b in per_seed)}; "
              f"through the lowest-energy R {exponent([lowest[l] for l in use]):.3f}")


if __name__ == "__main__":
    main()
