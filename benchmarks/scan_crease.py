"""Accuracy of analyze-scan's crease and R on generated accordion scans with known truth.

Two generators (``scan.synthetic``):

* ``scan_of_state``: the flat sheet on a 0.6 mm grid mapped through a simulated
  equilibrium state of three geometries (``compare.simulation.truth_state`` at
  h = w/1.5), noise 0.1 mm, 3 holes, 0.5% outliers, random pose.  Truth: the simulated
  central crease and the R the shared measurement gives on it.
* ``accordion_scan``: idealised geometry (sharp ridge on a circular arc, planar flanks),
  four parameter sets as in ``tests/scan/test_crease.py``.

For every scan: ``analyze-scan`` run in-process (default flags, with N, w and l), exit
code, R / R_true - 1, and the distance of each returned crease point to the true crease
(median, 95th percentile, max).  Refusals (exit 3, or R null) are counted, never scored.

    python benchmarks/scan_crease.py [--seeds 10]

Writes benchmarks/results/scan_crease.{md,json}.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from accordion.pattern import Pattern
from accordion.polyline import densify
from compare.simulation import truth_state
from scan.cli import main
from scan.synthetic import accordion_scan, scan_of_state

OUT = Path(__file__).resolve().parent / "results"

STATES = [  # (N, l, w, Psi0)
    (5, 30.0, 14.3, 120.0),
    (7, 25.0, 10.0, 100.0),
    # added 2026-12-13 as a validation geometry after the crease's end handling had been
    # tuned on the two above (docs/scan_accuracy.md, "The ends, and a validation set")
    (9, 40.0, 12.0, 90.0),
    # added 2026-12-13 (fifth session): six geometries the tracer had not seen, whose
    # seeds 21-28 and 31-38 found and checked the two cross-section fixes of that day
    # (docs/scan_accuracy.md, "Faces that bend, holes at the apex"); the rows here are
    # seeds 1-10, not used then
    (7, 50.0, 12.0, 110.0),
    (11, 30.0, 10.0, 100.0),
    (5, 20.0, 14.3, 90.0),
    (9, 20.0, 10.0, 120.0),
    (5, 45.0, 12.0, 80.0),
    (13, 40.0, 8.0, 100.0),
]
IDEAL = [
    {},
    {"R": 45.0, "spacing": 0.5, "flank_deg": 40.0},
    {"noise": 0.05, "N": 13, "w": 8.0, "l": 25.0, "R": 80.0},
    {"noise": 0.1},
    # long faces (l = 7 w): transverse folds sharper than the central crease
    {"N": 5, "w": 10.0, "l": 70.0, "spacing": 0.6},
    {"N": 9, "w": 14.3, "l": 100.0, "spacing": 0.6},
]


def analyse(V, F, N, w, l, tmp):
    """analyze-scan in-process on the vertices V and faces F (None: a point cloud), exported
    to a PLY in ``tmp``: (exit code, JSON result, seconds)."""
    path = Path(tmp) / "scan.ply"
    (trimesh.PointCloud(V) if F is None else trimesh.Trimesh(V, F, process=False)).export(path)
    buf, err = io.StringIO(), io.StringIO()
    t = time.perf_counter()
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(err):
        code = main([str(path), "--N", str(N), "--w-mm", str(w), "--l-mm", str(l), "--json", "--quiet"])
    return code, json.loads(buf.getvalue()), time.perf_counter() - t


def score(code, r, truth_pts, R_true, dt):
    row = {"exit": code, "seconds": round(dt, 2)}
    if code != 0:
        row["error"] = r.get("error")
        return row
    if r.get("R_mm") is None:  # straight within its uncertainty, or a zig-zag: no R to score
        row["error"] = "R null: " + "; ".join(r.get("warnings", []))[:300]
        return row
    d = cKDTree(truth_pts).query(np.asarray(r["crease_points"]))[0]
    row.update(R_rel=r["R_mm"] / R_true - 1, d_median=float(np.median(d)),
               d_p95=float(np.percentile(d, 95)), d_max=float(d.max()),
               end_to_edge_mm=r.get("crease_end_to_edge_mm"))
    return row


def summary(rows):
    ok = [r for r in rows if "R_rel" in r]  # exit 0 with an R (R null counts as refused)
    if not ok:
        return {"n": len(rows), "refused": len(rows)}
    R = np.abs([r["R_rel"] for r in ok])
    return {"n": len(rows), "refused": len(rows) - len(ok),
            "R_abs_rel_median": float(np.median(R)), "R_abs_rel_max": float(R.max()),
            "n_R_within_2pct": int((R <= 0.02).sum()),
            "d_median": float(np.median([r["d_median"] for r in ok])),
            "d_p95_median": float(np.median([r["d_p95"] for r in ok])),
            "d_max_median": float(np.median([r["d_max"] for r in ok])),
            "d_max_worst": float(max(r["d_max"] for r in ok)),
            "n_max_within_0.3": int(sum(r["d_max"] <= 0.3 for r in ok)),
            "seconds_median": float(np.median([r["seconds"] for r in rows]))}


def main_(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    args = ap.parse_args(argv)
    results = {"states": [], "ideal": []}
    with tempfile.TemporaryDirectory() as tmp:
        for N, l, w, psi in STATES:
            sim = truth_state(Pattern.from_mm_deg(N, l, w, psi0_deg=psi), "medium", h_mm=w / 1.5)
            rows = []
            for seed in range(1, args.seeds + 1):
                A = scan_of_state(sim.vertices, sim.faces, sim.rest_vertices, sim.crease, N, w, l,
                                  spacing=0.6, noise=0.1, rng=np.random.default_rng(seed))
                code, r, dt = analyse(A.vertices, A.faces, N, w, l, tmp)
                rows.append({"seed": seed, **score(code, r, densify(A.crease, 50), A.R, dt)})
                print(f"state N={N} l={l} w={w} psi0={psi} seed {seed}: {rows[-1]}", file=sys.stderr, flush=True)
            results["states"].append({"N": N, "l_mm": l, "w_mm": w, "psi0_deg": psi, "R_true_mm": A.R,
                                      "rows": rows, "summary": summary(rows)})
        for k, kw in enumerate(IDEAL):
            rows = []
            for seed in range(1, args.seeds + 1):
                A = accordion_scan(rng=np.random.default_rng(100 * k + seed), **kw)
                code, r, dt = analyse(A.vertices, A.faces, A.N, A.w, A.l, tmp)
                rows.append({"seed": 100 * k + seed, **score(code, r, A.crease, A.R, dt)})
                print(f"ideal {kw} seed {100 * k + seed}: {rows[-1]}", file=sys.stderr, flush=True)
            results["ideal"].append({"params": kw, "rows": rows, "summary": summary(rows)})
    OUT.mkdir(exist_ok=True)
    (OUT / "scan_crease.json").write_text(json.dumps(results, indent=1))
    lines = ["# analyze-scan: crease and R on generated scans", "",
             "`python benchmarks/scan_crease.py` (this file is its output). Per set: scans analysed "
             "(refused = exit 3 or R null, not scored), |R/R_true - 1| median and max, how many within 2%, "
             "distance of the crease points to the true crease (median over scans of the median, "
             "of the 95th percentile and of the max; the worst max), how many scans have every "
             "point within 0.3 mm, and the median wall time of one analyze-scan run.", "",
             "| scans | refused | R median | R max | R within 2% | d median | d p95 | d max (median) "
             "| d max (worst) | max <= 0.3 mm | s/scan |", "|---|---|---|---|---|---|---|---|---|---|---|"]

    def row(name, s):
        if "R_abs_rel_max" not in s:
            return f"| {name} | {s['refused']}/{s['n']} | - | - | - | - | - | - | - | - | - |"
        ok = s["n"] - s["refused"]
        return (f"| {name} | {s['refused']}/{s['n']} | {100 * s['R_abs_rel_median']:.2f}% | "
                f"{100 * s['R_abs_rel_max']:.2f}% | {s['n_R_within_2pct']}/{ok} | {s['d_median']:.3f} | "
                f"{s['d_p95_median']:.2f} | {s['d_max_median']:.2f} | {s['d_max_worst']:.2f} | "
                f"{s['n_max_within_0.3']}/{ok} | {s['seconds_median']:.1f} |")

    for st in results["states"]:
        lines.append(row(f"simulated N={st['N']} l={st['l_mm']:g} w={st['w_mm']:g} Psi0={st['psi0_deg']:g} "
                         f"(R {st['R_true_mm']:.1f} mm)", st["summary"]))
    for it in results["ideal"]:
        lines.append(row(f"idealised {it['params'] or 'defaults'}", it["summary"]))
    (OUT / "scan_crease.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main_()
