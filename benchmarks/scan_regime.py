"""The regime measured by analyze-scan against the simulation's own, on scans of
simulated states, and against exact values on idealised accordions.

* Simulated states (``compare.simulation.truth_state``, h = w/1.5): scanned with
  ``scan.synthetic.scan_of_state`` (0.6 mm grid, noise 0.1 mm, 3 holes, 0.5% outliers,
  random pose).  Truth: the simulation's regime and its evidence (twist contrast, free-edge
  tips), decided by the same rule (``accordion.regime``).  Includes regime II states with
  long faces, which analyze-scan refuses today (crease not traced to the ends): the
  refusals are counted with their reasons.
* Idealised accordions (``scan.synthetic.accordion_scan``): the exact twist contrast from
  the surface's formula (``scan.synthetic.ideal_twist_contrast``), and copies with
  buckled free edges (``buckle_free_edges``: regime III by construction).

    python benchmarks/scan_regime.py [--seeds 5]

Writes benchmarks/results/scan_regime.{md,json}.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scan_crease import analyse  # the same in-process analyze-scan run (benchmarks/ is on the path)

from accordion.pattern import Pattern
from compare.simulation import truth_state
from scan.synthetic import accordion_scan, buckle_free_edges, ideal_twist_contrast, scan_of_state

OUT = Path(__file__).resolve().parent / "results"

STATES = [  # (N, l, w, Psi0)
    (5, 30.0, 14.3, 120.0),
    (7, 25.0, 10.0, 100.0),
    (7, 15.0, 10.0, 90.0),
    (9, 100.0, 14.3, 90.0),
    (5, 70.0, 10.0, 90.0),
    (11, 56.0, 8.0, 90.0),
]


def row_of(code, r, dt, R_true):
    row = {"exit": code, "seconds": round(dt, 2)}
    if code != 0:
        row["error"] = r.get("error")
        return row
    ev = r["regime_evidence"]
    row["R_rel"] = r["R_mm"] / R_true - 1  # an analysed scan's R must be right too
    row.update(regime=r["regime"], contrast=ev["twist_contrast"], contrast_ci95=ev["twist_contrast_ci95"],
               edge=ev["edge_out_of_plane"], n_tips=ev["n_tips"], folds=ev["n_junction_folds"],
               regime_seconds=round(ev["elapsed_s"], 3))
    return row


def _reason(err):
    """The kind of refusal, without the numbers of the one scan."""
    for key, short in (("covers", "crease traced only in part"), ("junctions", "no transverse folds at the junctions"),
                       ("not an arc", "not an arc"), ("too short", "crease too short"),
                       ("only", "crease too short"), ("no sharp ridge", "no ridge")):
        if key in err:
            return short
    return err[:60]


def fmt(x, nd=3):
    return "-" if x is None else (f"{x:.{nd}g}" if isinstance(x, float) else str(x))


def main_(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    args = ap.parse_args(argv)
    seeds = range(1, args.seeds + 1)
    res = {"states": [], "ideal": []}
    with tempfile.TemporaryDirectory() as tmp:
        for N, l, w, psi in STATES:
            t = time.perf_counter()
            sim = truth_state(Pattern.from_mm_deg(N, l, w, psi0_deg=psi), "medium", h_mm=w / 1.5)
            ev = sim.summary["regime_evidence"]
            st = {"N": N, "l_mm": l, "w_mm": w, "psi0_deg": psi, "sim_seconds": round(time.perf_counter() - t, 1),
                  "sim_regime": ev["regime"], "sim_contrast": ev["twist_contrast"],
                  "sim_edge": ev["edge_out_of_plane"], "rows": []}
            for seed in seeds:
                A = scan_of_state(sim.vertices, sim.faces, sim.rest_vertices, sim.crease, N, w, l,
                                  spacing=0.6, noise=0.1, rng=np.random.default_rng(seed))
                st["rows"].append({"seed": seed, **row_of(*analyse(A.vertices, A.faces, N, w, l, tmp), A.R)})
                print(f"state {N} {l} {w} {psi} seed {seed}: {st['rows'][-1]}", file=sys.stderr, flush=True)
            res["states"].append(st)
        for pleat in (0.09, 0.2):
            it = {"case": f"idealised, pleat {pleat}", "exact_contrast": ideal_twist_contrast(pleat=pleat),
                  "expected_regime": "I", "rows": []}
            for seed in seeds:
                A = accordion_scan(pleat=pleat, rng=np.random.default_rng(seed))
                it["rows"].append({"seed": seed, **row_of(*analyse(A.vertices, A.faces, 9, 10.0, 30.0, tmp), A.R)})
                print(f"{it['case']} seed {seed}: {it['rows'][-1]}", file=sys.stderr, flush=True)
            res["ideal"].append(it)
        it = {"case": "idealised, buckled free edges", "exact_contrast": None, "expected_regime": "III", "rows": []}
        for seed in seeds:
            B = buckle_free_edges(accordion_scan(pose=False, rng=np.random.default_rng(seed)))
            it["rows"].append({"seed": seed, **row_of(*analyse(B.vertices, B.faces, 9, 10.0, 30.0, tmp), B.R)})
            print(f"{it['case']} seed {seed}: {it['rows'][-1]}", file=sys.stderr, flush=True)
        res["ideal"].append(it)
    OUT.mkdir(exist_ok=True)
    (OUT / "scan_regime.json").write_text(json.dumps(res, indent=1))
    lines = ["# analyze-scan: the regime measured on scans", "",
             "`python benchmarks/scan_regime.py` (this file is its output). Scans of simulated states "
             "(0.6 mm grid, 0.1 mm noise, 3 holes, 0.5% outliers, random pose) against the simulation's "
             "own regime and twist contrast (the same rule, `accordion.regime`), and idealised accordions "
             "against their exact contrast. Per case: scans analysed / refused (exit 3, with the reason), "
             "how many report the expected regime, the measured contrast (median and range) against the "
             "truth, the largest free-edge out-of-plane number (threshold 0.02), and the median time of "
             "the regime measurement itself; R max: the largest |R / R_true - 1| of the analysed scans.", "",
             "| case | truth: regime, contrast | analysed | same regime | undecided | contrast median (range) "
             "| edge max | R max | s (regime) | refusals |", "|---|---|---|---|---|---|---|---|---|---|"]

    def line(name, regime, contrast, rows):
        ok = [r for r in rows if r["exit"] == 0]
        same = sum(r["regime"] == regime for r in ok)
        und = sum(r["regime"] is None for r in ok)
        cs = [r["contrast"] for r in ok if r["contrast"] is not None]
        edges = [e for r in ok for e in r["edge"] if e is not None]
        errs = sorted({_reason(r.get("error") or "") for r in rows if r["exit"] != 0})
        cstr = f"{np.median(cs):.3g} ({min(cs):.3g}-{max(cs):.3g})" if cs else "-"
        rerr = max((abs(r["R_rel"]) for r in ok), default=None)
        return (f"| {name} | {regime}, {fmt(contrast)} | {len(ok)}/{len(rows)} | {same}/{len(ok)} | {und} | {cstr} "
                f"| {fmt(max(edges) if edges else None, 2)} | {'-' if rerr is None else f'{100 * rerr:.2f}%'} | "
                f"{fmt(float(np.median([r['regime_seconds'] for r in ok])) if ok else None, 2)} | "
                f"{'; '.join(e for e in errs if e) or '-'} |")

    for st in res["states"]:
        lines.append(line(f"simulated N={st['N']} l={st['l_mm']:g} w={st['w_mm']:g} Psi0={st['psi0_deg']:g} "
                          f"(l/w {st['l_mm'] / st['w_mm']:.1f})", st["sim_regime"], st["sim_contrast"], st["rows"]))
    for it in res["ideal"]:
        lines.append(line(it["case"], it["expected_regime"], it["exact_contrast"], it["rows"]))
    (OUT / "scan_regime.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main_()
