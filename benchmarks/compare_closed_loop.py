"""Closed loop through a scan: simulate, scan, analyse, fit Psi0 (issue 7).

N = 5, l = 30, w = 14.3 mm simulated at Psi0 = 100, 120, 140 deg (graded shell,
h = w/1.5); each state sampled by ``scan.synthetic.scan_of_state`` (0.6 mm grid, 0.1 mm
noise, 3 holes, 0.5% outliers, random pose; seeds 1-3) and given to
``compare-accordion SCAN.ply --N 5 --l-mm 30 --w-mm 14.3 --h-mm 9.533 --fit-psi0
--psi0-range 80,175``.

    python benchmarks/compare_closed_loop.py

Writes benchmarks/results/compare_closed_loop.md.
"""

from __future__ import annotations

import contextlib
import io
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import trimesh

from accordion.pattern import Pattern
from compare.cli import main
from compare.simulation import run_simulation
from scan.synthetic import scan_of_state

OUT = Path(__file__).resolve().parent / "results" / "compare_closed_loop.md"
H = 14.3 / 1.5


def run():
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "loop.ply"
        for psi in (100.0, 120.0, 140.0):
            sim = run_simulation(Pattern.from_mm_deg(5, 30.0, 14.3, psi0_deg=psi), "medium", h_mm=H)
            for seed in (1, 2, 3):
                A = scan_of_state(sim.vertices, sim.faces, sim.rest_vertices, sim.crease, 5, 14.3, 30.0,
                                  spacing=0.6, noise=0.1, rng=np.random.default_rng(seed))
                trimesh.Trimesh(A.vertices, A.faces, process=False).export(path)
                buf = io.StringIO()
                t = time.perf_counter()
                with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(io.StringIO()):
                    code = main([str(path), "--N", "5", "--l-mm", "30", "--w-mm", "14.3", "--h-mm", f"{H:.6g}",
                                 "--fit-psi0", "--psi0-range", "80,175", "--json", "--quiet"])
                r = json.loads(buf.getvalue())
                rows.append((psi, seed, code, r, A.R, time.perf_counter() - t))
                print(rows[-1][:3], r.get("psi0_eff_deg"), file=sys.stderr, flush=True)
    lines = ["# Closed loop through a scan (issue 7)", "", "`python benchmarks/compare_closed_loop.py`; "
             "pattern N = 5, l = 30, w = 14.3 mm, h = w/1.5.", "",
             "| Psi0 true | seed | exit | R_exp / R_true - 1 | Psi0_eff (deg) | 95% interval | error (deg) "
             "| regime exp / sim | s |", "|---|---|---|---|---|---|---|---|---|"]
    for psi, seed, code, r, R_true, dt in rows:
        if code:
            lines.append(f"| {psi:g} | {seed} | {code} | - | - | - | - | - | {dt:.0f} |  <!-- {r.get('error')} -->")
            continue
        lo, hi = r["psi0_eff_ci95_deg"]
        lines.append(f"| {psi:g} | {seed} | 0 | {100 * (r['R_exp_mm'] / R_true - 1):+.2f}% | "
                     f"{r['psi0_eff_deg']:.2f} | [{lo:.2f}, {hi:.2f}] | {r['psi0_eff_deg'] - psi:+.2f} | "
                     f"{r['regime_exp']} / {r['regime_sim']} | {dt:.0f} |")
    ok = [r["psi0_eff_deg"] - psi for psi, _, code, r, _, _ in rows if code == 0]
    lines += ["", f"{len(ok)}/{len(rows)} analysed; |Psi0 error| max {max(map(abs, ok)):.2f} deg. "
              "The scan's regime is not measured (null): the regime half of the loop is open."]
    OUT.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    run()
