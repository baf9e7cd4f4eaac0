"""The path's share of R: a sweep's records over imperfection seeds, per length.

    .venv/bin/python scripts/seed_spread.py docs/figures/seeds.sqlite 6.5

For the records of element size H_MM (mm), per pattern (every other parameter but l_mm and
seed equal): per l, R of every seed, the spread (max - min over the lowest-energy R), the
lowest-energy R and its seed (all seeds whose total energy is within 1e-7 of it, relative,
when several reach the same state), the regime and twist contrast of every seed; then the
exponent b of R ~ l^b by least squares in log-log, per seed (those with every length of the
fit) and through the lowest-energy R of each length, over all lengths and without the
shortest.  Records that failed or have no R are listed, not silently left out.  The numbers
of docs/reproduction.md's "The path's share measured" come from it.
"""

from __future__ import annotations

import argparse
import collections
import sqlite3
import sys

import numpy as np

from sim.sweep import records

#: energies within this (relative) are one equilibrium (as simulate-accordion --seeds)
SAME_E = 1e-7


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("db")
    ap.add_argument("h_mm", type=float)
    args = ap.parse_args(argv)
    recs = records(sqlite3.connect(args.db), status=None)
    mine = [r for r in recs if r["params"]["h_mm"] is not None and abs(r["params"]["h_mm"] - args.h_mm) <= 1e-6]
    if not mine:
        sizes = sorted({r["params"]["h_mm"] for r in recs if r["params"]["h_mm"] is not None})
        print(f"error: no records with h_mm = {args.h_mm:g}; the database has h_mm = {sizes}", file=sys.stderr)
        return 2
    groups = collections.defaultdict(lambda: collections.defaultdict(dict))  # pattern -> l -> seed -> run
    for r in mine:
        p, res = r["params"], r["result"] or {}
        pattern = tuple(sorted((k, v) for k, v in p.items() if k not in ("l_mm", "seed")))
        if r["status"] != "ok" or res.get("R_mm") is None:
            print(f"left out: l = {p['l_mm']:g} seed {p['seed']}: {r['status']} ({r['message'] or 'no R'})")
            continue
        ev = res.get("regime_evidence") or {}
        groups[pattern][p["l_mm"]][p["seed"]] = (res["R_mm"], res["energy"]["total"], res.get("regime"),
                                                 ev.get("twist_contrast"))
    for pattern, by in groups.items():
        print("pattern:", ", ".join(f"{k}={v}" for k, v in pattern))
        _report(by)
    return 0


def _report(by: dict) -> None:
    print("| l, mm | R per seed, mm | spread | lowest energy: R (seeds) | regime (twist contrast) per seed |")
    print("|---|---|---|---|---|")
    lowest = {}
    for l in sorted(by):
        runs = by[l]
        E0 = min(E for _, E, _, _ in runs.values())
        best = sorted(s for s in runs if runs[s][1] - E0 <= SAME_E * abs(E0))
        lowest[l] = runs[best[0]][0]
        Rs = [runs[s][0] for s in runs]
        print(f"| {l:g} | {', '.join(f'{s}: {runs[s][0]:.2f}' for s in sorted(runs))} | "
              f"{(max(Rs) - min(Rs)) / lowest[l]:.1%} | {lowest[l]:.2f} ({', '.join(map(str, best))}) | "
              + ", ".join(f"{s}: {runs[s][2]}" + (f" ({runs[s][3]:.2f})" if runs[s][3] is not None else "")
                          for s in sorted(runs)) + " |")
    ls = sorted(by)
    for first in ls[:2]:
        use = [l for l in ls if l >= first]
        if len(use) < 2:
            continue
        seeds = sorted(set.intersection(*(set(by[l]) for l in use)))

        def exponent(Rs, use=use):
            return float(np.polyfit(np.log(use), np.log(Rs), 1)[0])

        per_seed = [f"{s}: {exponent([by[l][s][0] for l in use]):.3f}" for s in seeds]
        print(f"l >= {first:g}: exponent per seed {', '.join(per_seed)}; "
              f"through the lowest-energy R {exponent([lowest[l] for l in use]):.3f}")


if __name__ == "__main__":
    sys.exit(main())
