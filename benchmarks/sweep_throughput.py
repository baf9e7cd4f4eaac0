"""Sweep throughput: simulations per minute through ``sweep-accordion`` on this machine.

A fixed small grid (N = 5, 7, 9; l = 1.5 w, 3 w; w = 14.3 mm) is swept into a fresh
SQLite database at ``coarse`` and at ``medium`` (the graded shell), with 1 and 2 local
worker processes.  The wall time includes process start, the database writes and the
summaries (observables, regime), i.e. what a user waits for.

    .venv/bin/python benchmarks/sweep_throughput.py [--quick]

Writes benchmarks/results/sweep_throughput.csv and .md.  Numbers depend on the machine
(the committed ones: 2 shared cores); rerun before quoting.
"""

from __future__ import annotations

import argparse
import csv
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

OUT = Path(__file__).parent / "results"
ROOT = Path(__file__).resolve().parents[1]
GRID = "N=5,7,9;l_mm=21.45,42.9;w_mm=14.3"


def sweep(resolution: str, workers: int, grid: str) -> dict:
    with tempfile.TemporaryDirectory() as d:
        db = Path(d) / "s.sqlite"
        cmd = [sys.executable, "-m", "sim.sweep_cli", "--grid", grid, "--resolution", resolution, "--db", str(db),
               "--workers", str(workers), "--json", "--quiet"]
        t0 = time.perf_counter()
        res = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True,
                             env={**os.environ, "PYTHONPATH": str(ROOT)})
        wall = time.perf_counter() - t0
        import json

        stats = json.loads(res.stdout) if res.stdout.strip() else {}
    n = int(stats.get("ran", 0))
    return {"resolution": resolution, "workers": workers, "runs": n, "ok": stats.get("ok"),
            "failed": stats.get("failed"), "wall_s": round(wall, 2),
            "runs_per_min": round(60.0 * n / wall, 2) if wall > 0 else None, "exit": res.returncode}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="N = 5 only")
    args = ap.parse_args()
    grid = "N=5;l_mm=21.45,42.9;w_mm=14.3" if args.quick else GRID
    rows = []
    for resolution in ("coarse", "medium"):
        for workers in (1, 2):
            r = sweep(resolution, workers, grid)
            rows.append(r)
            print(r, flush=True)
    OUT.mkdir(exist_ok=True)
    with open(OUT / "sweep_throughput.csv", "w", newline="") as fh:
        wr = csv.DictWriter(fh, list(rows[0]))
        wr.writeheader()
        wr.writerows(rows)
    lines = ["# Sweep throughput", "", f"Grid `{grid}`, command `{' '.join(sys.argv)}`, "
             f"{os.cpu_count()} CPUs, {time.strftime('%Y-%m-%d')}.", "",
             "| resolution | workers | runs | ok | wall (s) | runs / min |", "|---|---|---|---|---|---|"]
    lines += [f"| {r['resolution']} | {r['workers']} | {r['runs']} | {r['ok']} | {r['wall_s']} | {r['runs_per_min']} |"
              for r in rows]
    (OUT / "sweep_throughput.md").write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
