"""`make demo`, scan part: generate a SYNTHETIC accordion scan, run analyze-scan, append to report.md.

    python scripts/demo_scan.py OUTDIR
"""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from scan.synthetic import accordion_scan

out = Path(sys.argv[1])
A = accordion_scan(rng=np.random.default_rng(0))
mesh = out / "accordion_scan_synthetic.ply"
trimesh.Trimesh(A.vertices, A.faces, process=False).export(mesh)
cli = str(Path(sys.executable).parent / "analyze-scan")
res = subprocess.run([cli, str(mesh), "--N", "9", "--w-mm", "10",
                      "--l-mm", "30", "--json", "--out", str(out / "analyze-scan")],
                     capture_output=True, text=True, check=True)
(out / "analyze-scan.json").write_text(res.stdout)
d = json.loads(res.stdout)
dist = cKDTree(A.crease).query(np.array(d["crease_points"]))[0]
lines = ["", "## analyze-scan", "",
         "Input: a SYNTHETIC accordion scan (scan/synthetic.py: N = 9, w = 10 mm, l = 30 mm, R = 60 mm, "
         "0.4 mm spacing, 0.1 mm noise, 3 holes, 0.5% outliers, random pose).", "",
         f"- R = {d['R_mm']:.3f} mm (truth {A.R:g} mm, error {100 * (d['R_mm'] / A.R - 1):+.2f}%), "
         f"95% CI {[round(v, 3) for v in d['R_mm_ci95']]}",
         f"- crease polyline: {len(dist)} points, max distance to the true crease {dist.max():.3f} mm",
         f"- kappa (Eq. 1) = {d['kappa_discrete_per_mm']:.5f} 1/mm; curvature support "
         f"{d['curvature']['support_mm']:.2f} mm (filter scale {d['curvature']['filter_scale']:g})",
         "", "![curvature](analyze-scan/curvature.png)", ""]
with open(out / "report.md", "a") as f:
    f.write("\n".join(lines))
