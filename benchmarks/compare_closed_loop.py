"""Closed loop through a scan: simulate, scan, analyse, fit Psi0 (issue 7).

N = 5, l = 30, w = 14.3 mm simulated at Psi0 = 100, 120, 140 deg and N = 7, l = 15,
w = 10 mm at 90 and 110 deg (graded shell, h = w/1.5); each state sampled by
``scan.synthetic.scan_of_state`` (0.6 mm grid, 0.1 mm noise, 3 holes, 0.5% outliers,
random pose; seeds 1-3) and given to ``compare-accordion SCAN.ply --N .. --l-mm ..
--w-mm .. --h-mm w/1.5 --fit-psi0 --psi0-range 80,175``.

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


PATTERNS = [  # (N, l, w, rest angles): the first at the I/II threshold (twist contrast 1.76-2.0 over
    # Psi0 = 100-140), the second clearly in regime I at 90 deg (1.59) and nearer it at 110 (1.87)
    (5, 30.0, 14.3, (100.0, 120.0, 140.0)),
    (7, 15.0, 10.0, (90.0, 110.0)),
]


def run():
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "loop.ply"
        for N, l, w, psis in PATTERNS:
            h = w / 1.5
            for psi in psis:
                sim = run_simulation(Pattern.from_mm_deg(N, l, w, psi0_deg=psi), "medium", h_mm=h)
                truth = sim.summary["regime_evidence"]
                for seed in (1, 2, 3):
                    A = scan_of_state(sim.vertices, sim.faces, sim.rest_vertices, sim.crease, N, w, l,
                                      spacing=0.6, noise=0.1, rng=np.random.default_rng(seed))
                    trimesh.Trimesh(A.vertices, A.faces, process=False).export(path)
                    buf = io.StringIO()
                    t = time.perf_counter()
                    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(io.StringIO()):
                        code = main([str(path), "--N", str(N), "--l-mm", f"{l:g}", "--w-mm", f"{w:g}",
                                     "--h-mm", f"{h:.6g}", "--fit-psi0", "--psi0-range", "80,175", "--json",
                                     "--quiet"])
                    r = json.loads(buf.getvalue())
                    rows.append(((N, l, w), psi, seed, code, r, A.R, truth, time.perf_counter() - t))
                    print(rows[-1][:4], r.get("psi0_eff_deg"), file=sys.stderr, flush=True)
    lines = ["# Closed loop through a scan (issue 7)", "", "`python benchmarks/compare_closed_loop.py`; "
             "h = w/1.5.  Regime columns: the scan's (analyze-scan inside compare-accordion), the "
             "simulation's nearest Psi0_eff (what `regimes_agree_at_psi0_eff` compares), the scanned state's "
             "own (the truth, with its twist contrast; the faceting threshold is 2) and, in brackets, the "
             "simulation's at the default --psi0-deg 90.", "",
             "| pattern N, l, w | Psi0 true | seed | exit | R_exp / R_true - 1 | Psi0_eff (deg) | 95% interval "
             "| error (deg) | regime: scan / sim at Psi0_eff / true state (contrast) (/ sim at 90) | s |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for (N, l, w), psi, seed, code, r, R_true, truth, dt in rows:
        pat = f"{N}, {l:g}, {w:g}"
        true_reg = f"{truth['regime']} ({truth['twist_contrast']:.2f})"
        if code:
            lines.append(f"| {pat} | {psi:g} | {seed} | {code} | - | - | - | - | - / - / {true_reg} | {dt:.0f} |"
                         f"  <!-- {r.get('error')} -->")
            continue
        lo, hi = r["psi0_eff_ci95_deg"]
        lines.append(f"| {pat} | {psi:g} | {seed} | 0 | {100 * (r['R_exp_mm'] / R_true - 1):+.2f}% | "
                     f"{r['psi0_eff_deg']:.2f} | [{lo:.2f}, {hi:.2f}] | {r['psi0_eff_deg'] - psi:+.2f} | "
                     f"{r['regime_exp']} / {r['regime_sim_at_psi0_eff']} / {true_reg} (/ {r['regime_sim']}) | "
                     f"{dt:.0f} |")
    ok = [r for *_, code, r, _, _, _ in rows if code == 0]
    err = [r["psi0_eff_deg"] - psi for _, psi, _, code, r, *_ in rows if code == 0]
    agree = [r["regimes_agree_at_psi0_eff"] for r in ok]
    truth_agree = [r["regime_exp"] == truth["regime"] for *_, code, r, _, truth, _ in rows
                   if code == 0 and r["regime_exp"] is not None]
    lines += ["", f"{len(ok)}/{len(rows)} analysed; |Psi0 error| max {max(map(abs, err)):.2f} deg. The scan's "
              f"regime: decided in {len(truth_agree)}/{len(ok)} (undecided where its contrast's 95% interval "
              f"holds the threshold), and then the scanned state's own in {sum(truth_agree)}/{len(truth_agree)}; "
              f"the simulation's at Psi0_eff in {sum(a is True for a in agree)}/{len(ok)} "
              f"(different in {sum(a is False for a in agree)}, undecided on either side in "
              f"{sum(a is None for a in agree)})."]
    OUT.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    run()
