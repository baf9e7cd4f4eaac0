"""analyze-scan on held-out accordion scans: every parameter drawn at random, none tuned on.

The fixed sets of ``benchmarks/scan_crease.py`` and ``scan_regime.py`` are the ones the
tracer was developed on.  Here each scan's pattern and scan settings are drawn from
ranges that cover the issue's (mean edge 0.3-0.6 mm, noise 0-0.1 mm, the generator's
holes, 0.5% outliers and random pose), from a seeded generator, so that the numbers
say how the tool does on data nobody looked at before:

* idealised accordions (``scan.synthetic.accordion_scan``): N in {3, ..., 19}, w 6-25 mm,
  l 1-6 w (at most 80 mm), R 0.35-2 (N+1) w, flank angle 20-50 deg, pleat 0.03-0.2,
  arc or polygonal crease.  Truth: the shared measurement (``measure_crease``) on the
  true crease, densified (for the polygonal crease the best-fit radius of the polygon,
  which differs from the circle through its vertices by O(dtheta^2)).
* simulated states (``compare.simulation.truth_state`` at h = w/1.5): N in {5, ..., 13},
  w 8-20 mm ((N+1) w <= 200 mm), l 1.2-5 w, Psi0 80-130 deg; three scans of each
  (``scan.synthetic.scan_of_state``).  Truth: ``measure_crease`` on the simulated crease.

For every scan: analyze-scan in-process (default flags with N, w, l), exit code, R error,
distance of the crease points to the true crease, the crease ends' distance to the
sheet's edge, and (simulated) the regime against the simulation's.

    python benchmarks/scan_heldout.py [--ideal 80] [--states 40] [--resume]

Writes benchmarks/results/scan_heldout.{md,jsonl}; ``--resume`` keeps the rows already
in the jsonl (progress on stderr).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import tempfile
from pathlib import Path

import numpy as np
from scan_crease import analyse  # the same in-process analyze-scan run (benchmarks/ is on the path)
from scan_crease import score as crease_score

from accordion.measure import measure_crease
from accordion.pattern import Pattern
from accordion.polyline import densify
from compare.simulation import truth_state
from scan.synthetic import accordion_scan, scan_of_state

OUT = Path(__file__).resolve().parent / "results"
IDEAL_SEED, STATE_SEED = 10_000, 20_000


def ideal_params(rng) -> dict:
    N = int(rng.choice([3, 5, 7, 9, 11, 13, 15, 19]))
    w = float(rng.uniform(6, 25))
    while (N + 1) * w > 260:
        w *= 0.8
    L = (N + 1) * w
    l = min(float(w * rng.uniform(1.0, 6.0)), 80.0)
    spacing = float(rng.uniform(0.3, 0.6))
    while L * 2 * l / spacing**2 > 250_000:  # at most ~250k vertices: minutes, not hours
        spacing *= 1.1
    return dict(R=float(L * rng.uniform(0.35, 2.0)), N=N, w=w, l=l, spacing=spacing,
                noise=float(rng.uniform(0, 0.1)), flank_deg=float(rng.uniform(20, 50)),
                pleat=float(rng.uniform(0.03, 0.2)), polygonal=bool(rng.random() < 0.5))


def state_params(rng) -> tuple:
    N = int(rng.choice([5, 7, 9, 11, 13]))
    w = float(rng.uniform(8, 20))
    while (N + 1) * w > 200:
        w *= 0.85
    l = float(w * rng.uniform(1.2, 5.0))
    return N, round(w, 2), round(l, 2), round(float(rng.uniform(80, 130)), 1)


def score(code, r, truth, R_true, dt) -> dict:
    """``benchmarks/scan_crease.py``'s scoring of one run, with the regime and R's interval."""
    row = crease_score(code, r, truth, R_true, dt)
    if "R_rel" in row:
        row.update(regime=r.get("regime"), R_ci95=r.get("R_mm_ci95"))
    return row


def ideal_rows(seeds, done, tmp):
    for k in seeds:
        if ("ideal", k) in done:
            continue
        rng = np.random.default_rng(IDEAL_SEED + k)
        p = ideal_params(rng)
        A = accordion_scan(**p, rng=rng)
        truth = densify(A.crease, 5) if p["polygonal"] else A.crease
        R_true = measure_crease(truth, N=p["N"], w=p["w"]).R
        code, r, dt = analyse(A.vertices, A.faces, p["N"], p["w"], p["l"], tmp)
        yield {"kind": "ideal", "seed": k, **p, "R_true": R_true, "n_vertices": len(A.vertices),
               **score(code, r, truth, R_true, dt)}


def state_rows(states, done, tmp):
    for k in states:
        if all(("state", k, j) in done for j in range(3)):
            continue
        rng = np.random.default_rng(STATE_SEED + k)
        N, w, l, psi = state_params(rng)
        sim = truth_state(Pattern.from_mm_deg(N, l, w, psi0_deg=psi), "medium", h_mm=w / 1.5)
        if sim is None:
            yield {"kind": "state", "state": k, "scan": 0, "N": N, "w": w, "l": l, "psi0_deg": psi,
                   "error": "simulation failed"}
            continue
        R_true = measure_crease(densify(sim.crease, 20), N=N, w=w).R
        for j in range(3):
            sp, nz = float(rng.uniform(0.3, 0.6)), float(rng.uniform(0, 0.1))
            if ("state", k, j) in done:  # the draws above keep the later scans' settings
                continue
            A = scan_of_state(sim.vertices, sim.faces, sim.rest_vertices, sim.crease, N, w, l, spacing=sp,
                              noise=nz, rng=np.random.default_rng(100 * k + j))
            code, r, dt = analyse(A.vertices, A.faces, N, w, l, tmp)
            truth = densify(A.crease, 50)  # in the scan's random pose
            yield {"kind": "state", "state": k, "scan": j, "N": N, "w": w, "l": l, "psi0_deg": psi,
                   "R_true": R_true, "regime_true": sim.summary.get("regime"), "spacing": sp, "noise": nz,
                   "n_vertices": len(A.vertices), **score(code, r, truth, R_true, dt)}


def summary(rows) -> dict:
    ok = [r for r in rows if "R_rel" in r]
    out = {"n": len(rows), "analysed": len(ok)}
    if ok:
        E = np.abs([r["R_rel"] for r in ok])
        D = np.array([r["d_max"] for r in ok])
        out.update(R_median=float(np.median(E)), R_p90=float(np.percentile(E, 90)), R_max=float(E.max()),
                   R_within_2pct=int((E <= 0.02).sum()), d_median=float(np.median([r["d_median"] for r in ok])),
                   d_p95_median=float(np.median([r["d_p95"] for r in ok])), d_max_worst=float(D.max()),
                   d_max_within_03=int((D <= 0.3).sum()),
                   ends_max=max((max(r["end_to_edge_mm"]) for r in ok if r.get("end_to_edge_mm")), default=None),
                   seconds_median=float(np.median([r["seconds"] for r in rows if "seconds" in r])))
    return out


HELDOUT_PROVENANCE = ("Every scan's pattern and scan settings drawn at random (module docstring), none used "
                      "to develop the tool until 2026-12-15, when the crease's worst points on 11 of the "
                      "simulated states were looked into, and then (twenty-first session) the whole set "
                      "chose among ways to treat failed cross-sections next to the junctions: the rule "
                      "adopted was measured on these rows, so they no longer hold it out "
                      "(docs/scan_accuracy.md, \"Failed sections at the junctions\").")


def report(rows, title="analyze-scan on held-out scans (random parameters)",
           command="python benchmarks/scan_heldout.py", jsonl="scan_heldout.jsonl",
           provenance=HELDOUT_PROVENANCE) -> str:
    lines = [f"# {title}", "",
             f"`{command}` (this file is its output; rows in {jsonl}). {provenance} "
             "Refused: exit 3 (or R null), not scored.", "",
             "| set | scans | analysed | R median | R p90 | R max | R within 2% | d median | d p95 (median) "
             "| d max (worst) | d max <= 0.3 mm | ends to edge max, mm | s/scan |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, sel in (("idealised", [r for r in rows if r["kind"] == "ideal"]),
                      ("simulated states", [r for r in rows if r["kind"] == "state"])):
        if not sel:
            continue
        s = summary(sel)
        if not s.get("analysed"):
            lines.append(f"| {name} | {s['n']} | 0 | - | - | - | - | - | - | - | - | - | - |")
            continue
        a = s["analysed"]
        lines.append(f"| {name} | {s['n']} | {a} | {100 * s['R_median']:.2f}% | {100 * s['R_p90']:.2f}% | "
                     f"{100 * s['R_max']:.2f}% | {s['R_within_2pct']}/{a} | {s['d_median']:.3f} | "
                     f"{s['d_p95_median']:.2f} | {s['d_max_worst']:.2f} | {s['d_max_within_03']}/{a} | "
                     f"{s['ends_max'] if s['ends_max'] is None else round(s['ends_max'], 2)} | "
                     f"{s['seconds_median']:.1f} |")
    st = [r for r in rows if r["kind"] == "state" and "R_rel" in r]
    if st:
        same = sum(r["regime"] == r["regime_true"] for r in st)
        undecided = sum(r["regime"] is None for r in st)
        lines += ["", f"Regime on the analysed scans of simulated states: {same} the simulation's, {undecided} "
                      f"undecided, {len(st) - same - undecided} another."]
    for name, kind in (("idealised", "ideal"), ("simulated", "state")):
        if not any(r["kind"] == kind for r in rows):
            continue
        ci = [r for r in rows if r["kind"] == kind and "R_rel" in r and r.get("R_ci95")]
        inside = sum(r["R_ci95"][0] <= r["R_true"] <= r["R_ci95"][1] for r in ci)
        lines += ["", f"{name}: the true R inside the reported 95% interval (R_mm_ci95) on {inside} of {len(ci)} "
                      "analysed scans."]
    bad = [r for r in rows if "R_rel" in r and abs(r["R_rel"]) > 0.02]
    if bad:
        lines += ["", "Analysed scans with R beyond 2% of the truth:", ""]
        for r in bad:
            keys = ("N", "w", "l", "R", "psi0_deg", "spacing", "noise", "polygonal")
            desc = ", ".join(f"{k}={r[k]:.3g}" if isinstance(r[k], float) else f"{k}={r[k]}" for k in keys if k in r)
            lines.append(f"- {r['kind']} {r.get('seed', r.get('state'))}: {desc}: R {100 * r['R_rel']:+.2f}%, "
                         f"95% interval {r['R_ci95']}, true {r['R_true']:.4g} mm")
    reasons: dict = {}
    for r in rows:
        if "error" in r:
            key = re.sub(r"\d+(\.\d+)?", "#", r["error"].split(":")[0]).replace("(N+#)", "(N+1)")[:80]
            reasons[key] = reasons.get(key, 0) + 1
    if reasons:
        lines += ["", "Refusals (exit 3), by message:", ""]
        lines += [f"- {n} x {k}" for k, n in sorted(reasons.items(), key=lambda kv: -kv[1])]
    return "\n".join(lines) + "\n"


def main_(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ideal", type=int, default=80, help="idealised scans (seeds 0 .. n-1)")
    ap.add_argument("--states", type=int, default=40, help="simulated states, three scans each")
    ap.add_argument("--resume", action="store_true", help="keep the rows already in the jsonl")
    args = ap.parse_args(argv)
    OUT.mkdir(exist_ok=True)
    path = OUT / "scan_heldout.jsonl"
    rows = [json.loads(x) for x in path.read_text().splitlines()] if args.resume and path.exists() else []
    done = set()
    for r in rows:  # a failed simulation's one row stands for its three scans
        if r["kind"] == "ideal":
            done.add(("ideal", r["seed"]))
        else:
            failed = r.get("error") == "simulation failed"
            done.update(("state", r["state"], j) for j in ((0, 1, 2) if failed else (r["scan"],)))
    mode = "a" if args.resume else "w"
    with tempfile.TemporaryDirectory() as tmp, path.open(mode) as f:
        for gen in (ideal_rows(range(args.ideal), done, tmp), state_rows(range(args.states), done, tmp)):
            for row in gen:
                rows.append(row)
                f.write(json.dumps(row) + "\n")
                f.flush()
                print(f"{row['kind']} {row.get('seed', row.get('state'))}: exit {row.get('exit')} "
                      f"R {row.get('R_rel')}", file=sys.stderr, flush=True)
    (OUT / "scan_heldout.md").write_text(report(rows))
    sys.stdout.write(report(rows))


if __name__ == "__main__":
    main_()
