"""analyze-scan on a ~1M-vertex generated accordion scan: time, peak memory, R, crease.

Accordion N = 19, w = 12 mm, l = 50 mm, R = 150 mm, spacing 0.16 mm (~0.94M vertices),
noise 0.05 mm, 3 holes, 0.5% outliers, random pose; binary PLY; analyze-scan run as a
subprocess (default settings: s = 10, eval_spacing 0.25) with its peak resident memory
read from getrusage.

    python benchmarks/scan_1m.py

Writes benchmarks/results/scan_1m.md.
"""

from __future__ import annotations

import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from scan.synthetic import accordion_scan

OUT = Path(__file__).parent / "results"


def main():
    A = accordion_scan(R=150.0, N=19, w=12.0, l=50.0, spacing=0.16, noise=0.05, rng=np.random.default_rng(11))
    with tempfile.TemporaryDirectory() as td:
        mesh = Path(td) / "accordion_1m.ply"
        trimesh.Trimesh(A.vertices, A.faces, process=False).export(mesh)
        cmd = [sys.executable, "-m", "scan.cli", str(mesh), "--json", "--N", "19", "--w-mm", "12",
               "--l-mm", "50", "--out", str(Path(td) / "out")]
        t = time.perf_counter()
        res = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t
        rss_gib = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 2**20
    if res.returncode != 0:
        raise SystemExit(res.stderr)
    d = json.loads(res.stdout)
    dist = cKDTree(A.crease).query(np.array(d["crease_points"]))[0]
    lines = [
        "# analyze-scan on a 1M-vertex scan", "", __doc__.split("\n\n")[1], "",
        f"- vertices: {len(A.vertices)}, faces: {len(A.faces)}",
        f"- wall-clock: {wall:.1f} s (command's own elapsed_s {d['elapsed_s']:.1f} s; includes reading and "
        "writing curvature.ply/png)",
        f"- peak resident memory: {rss_gib:.2f} GiB (limit in issue 6: 8 GiB)",
        f"- R: {d['R_mm']:.2f} mm (truth {A.R:g} mm, error {100 * (d['R_mm'] / A.R - 1):+.2f}%), "
        f"95% CI {d['R_mm_ci95']}",
        f"- crease points: {len(dist)}, distance to the true crease: median {np.median(dist):.3f} mm, "
        f"max {dist.max():.3f} mm",
        f"- support: {d['curvature']['support_mm']:.2f} mm, evaluated fraction "
        f"{d['curvature']['evaluated_fraction']:.2f}",
        f"- warnings: {d['warnings']}",
    ]
    OUT.mkdir(exist_ok=True)
    (OUT / "scan_1m.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
