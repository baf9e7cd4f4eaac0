"""Write out/demo/report.md from the demo's JSON results against the sample truth."""

import json
import sys
from pathlib import Path

out = Path(sys.argv[1])
res = json.loads((out / "measure-crease.json").read_text())
truth = json.loads(Path("sample_data/crease_N13_ideal.truth.json").read_text())
rows = [
    ("R (dense best-fit arc), mm", res["R_mm"], truth["R_dense_expected_mm"]),
    ("R_vertex (circle through vertices), mm", res["R_vertex_mm"], truth["R_vertex_mm"]),
    ("kappa of Eq. 1, 1/mm", res["kappa_discrete_per_mm"], truth["kappa_discrete_per_mm"]),
    ("mean turning angle, deg", sum(res["turning_angles_deg"]) / max(len(res["turning_angles_deg"]), 1),
     truth["turning_angle_deg"]),
]
lines = ["# creaselab demo report", "",
         "Input: `sample_data/crease_N13_ideal.csv`, a SYNTHETIC crease (see sample_data/generate.py).", "",
         "| quantity | measured | truth | relative error |", "|---|---|---|---|"]
for name, m, t in rows:
    lines.append(f"| {name} | {m:.6g} | {t:.6g} | {abs(m - t) / abs(t):.2e} |")
lines += ["", f"R 95% interval: {res['R_mm_ci95']} mm; arc {res['arc_angle_deg']:.1f} deg; "
          f"fit rms {res['fit_rms_mm']:.3g} mm.", "", "![fit](measure-crease/fit.png)", ""]
(out / "report.md").write_text("\n".join(lines))
