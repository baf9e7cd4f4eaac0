"""analyze-scan on idealised accordions with sharp central folds (flanks 55-70 deg).

``benchmarks/scan_heldout.py`` draws the central crease's flank angle from 20-50 deg (a
fold of 40-100 deg); a simulated state's central crease was seen folding by up to ~130 deg
on its end face (``docs/scan_accuracy.md``, "Sharp central folds").  Here every other parameter
is drawn as there (``scan_heldout.ideal_params``: N, w, l, R, spacing 0.3-0.6 mm, noise
0-0.1 mm, pleat, arc or polygon, the generator's holes, outliers and pose) from seeds of
their own, and the flank angle from 55-70 deg (folds of 110-140 deg).  Meshes, and the
same scans as point clouds (``--clouds``).

    python benchmarks/scan_sharp.py [--n 30] [--clouds]

Writes benchmarks/results/scan_sharp{,_clouds}.{md,jsonl} (progress on stderr).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np
from scan_crease import analyse  # benchmarks/ is on the path
from scan_heldout import ideal_params, report, score

from accordion.measure import measure_crease
from accordion.polyline import densify
from scan.synthetic import accordion_scan

OUT = Path(__file__).resolve().parent / "results"
SHARP_SEED = 30_000
FLANK_DEG = (55.0, 70.0)


def rows(n, clouds, tmp):
    for k in range(n):
        rng = np.random.default_rng(SHARP_SEED + k)
        p = ideal_params(rng)
        p["flank_deg"] = float(rng.uniform(*FLANK_DEG))
        A = accordion_scan(**p, rng=rng)
        truth = densify(A.crease, 5) if p["polygonal"] else A.crease
        R_true = measure_crease(truth, N=p["N"], w=p["w"]).R
        code, r, dt = analyse(A.vertices, None if clouds else A.faces, p["N"], p["w"], p["l"], tmp)
        yield {"kind": "ideal", "seed": k, **p, "R_true": R_true, "n_vertices": len(A.vertices),
               **score(code, r, truth, R_true, dt)}


def _name(clouds) -> str:
    """The results' file name (no suffix)."""
    return "scan_sharp_clouds" if clouds else "scan_sharp"


def sharp_report(rows_, clouds) -> str:
    """``scan_heldout.report`` of these rows, with this benchmark's title and provenance."""
    return report(rows_, title=f"analyze-scan on sharp folds (flanks {FLANK_DEG[0]:g}-{FLANK_DEG[1]:g} deg"
                               f"{', point clouds' if clouds else ''})",
                  command=f"python benchmarks/scan_sharp.py{' --clouds' if clouds else ''}",
                  jsonl=f"{_name(clouds)}.jsonl",
                  provenance="Every scan's pattern and scan settings drawn at random (module docstring); the "
                             "set was drawn to measure the flank-extent change of 2026-12-15 "
                             "(docs/scan_accuracy.md, \"Sharp central folds\"), whose cause was found on other "
                             "scans." + (" The point-cloud normal orientation's apex mean and its 45 deg gate "
                                         "(scan.io.orient_normals) were chosen on these clouds, so they are not "
                                         "held out for it." if clouds else ""))


def main_(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=30, help="scans (seeds 0 .. n-1)")
    ap.add_argument("--clouds", action="store_true", help="the same scans as point clouds")
    args = ap.parse_args(argv)
    OUT.mkdir(exist_ok=True)
    name = _name(args.clouds)
    out = []
    with tempfile.TemporaryDirectory() as tmp, (OUT / f"{name}.jsonl").open("w") as f:
        for row in rows(args.n, args.clouds, tmp):
            out.append(row)
            f.write(json.dumps(row) + "\n")
            f.flush()
            print(f"sharp {row['seed']}: exit {row['exit']} R {row.get('R_rel')} d_max {row.get('d_max')}",
                  file=sys.stderr, flush=True)
    text = sharp_report(out, args.clouds)
    (OUT / f"{name}.md").write_text(text)
    sys.stdout.write(text)


if __name__ == "__main__":
    main_()
