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
lines += ["## analyze-photo", "", "| photo | R measured (mm) | R truth (mm) | rel. error | scale source | "
          "R 95% interval (mm) |", "|---|---|---|---|---|---|"]
for name, img in (("photo_arch", "photo_arch_N13_checkerboard"), ("photo_bowl", "photo_bowl_N9_rolled"),
                  ("photo_noisy", "photo_noisy_N19"), ("photo_sim", "photo_sim_N7_l80")):
    r = json.loads((out / f"{name}.json").read_text())
    t = json.loads(Path(f"sample_data/{img}.truth.json").read_text())
    ci = r.get("R_mm_ci95") or [float("nan")] * 2
    lines.append(f"| {img} | {r['R_mm']:.2f} | {t['R_mm']:.2f} | {abs(r['R_mm'] / t['R_mm'] - 1):.2%} | "
                 f"{r['scale_source']} | [{ci[0]:.2f}, {ci[1]:.2f}] |")
c = json.loads((out / "compare.json").read_text())
lines += ["", "## compare-accordion (photo of a simulated state vs that simulation)", "",
          f"R_exp = {c['R_exp_mm']:.2f} mm, R_sim = {c['R_sim_mm']:.2f} mm, R_ratio = {c['R_ratio']:.4f}; "
          f"crease alignment rms {c['crease_alignment']['rms_mm']:.3f} mm. Full report: report.html."]
lines += ["", "![overlay](photo_arch/overlay.png)", "", "![profile](photo_arch/profile.png)", ""]
(out / "report.md").write_text("\n".join(lines))
