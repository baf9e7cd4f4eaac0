"""Where analyze-scan's crease errors come from on scans of simulated states: the true
crease's shape, and the cross-sections' error against the distance to the nearest junction.

Two measurements (issue 6, the 0.3 mm crease target):

* the true central crease of each simulated state of ``benchmarks/scan_crease.py``
  (``compare.simulation.truth_state`` at h = w/1.5): its largest distance from its
  SVD plane, and how far that out-of-plane coordinate is from a piecewise-linear function
  with a knot at every junction (the junctions are w apart along the crease);
* on noise-free scans of two states (``scan.synthetic.scan_of_state``, noise 0, holes and
  outliers as in the benchmark), the raw cross-section apexes - the points
  ``scan.crease._finish`` receives, before any smoothing along the crease, read by wrapping
  ``scan.crease._smooth_along`` for the run - binned by their distance to the nearest
  junction (in w): mean sideways (normal to the true crease's plane) and in-plane error,
  and the largest distance to the true crease.

    python benchmarks/scan_crease_junctions.py

Writes benchmarks/results/scan_crease_junctions.{md,json}.
"""

from __future__ import annotations

import contextlib
import io
import json
import tempfile
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial import cKDTree

import scan.crease
from accordion.pattern import Pattern
from accordion.plane import fit_plane
from accordion.polyline import arc_length, densify
from compare.simulation import truth_state
from scan.cli import main
from scan.synthetic import scan_of_state

OUT = Path(__file__).resolve().parent / "results"
STATES = [(5, 30.0, 14.3, 120.0), (7, 25.0, 10.0, 100.0), (9, 40.0, 12.0, 90.0), (7, 50.0, 12.0, 110.0),
          (11, 30.0, 10.0, 100.0), (5, 20.0, 14.3, 90.0), (9, 20.0, 10.0, 120.0), (5, 45.0, 12.0, 80.0),
          (13, 40.0, 8.0, 100.0)]
SCANNED = [((11, 30.0, 10.0, 100.0), 8), ((5, 30.0, 14.3, 120.0), 1)]  # (state, seed)
BINS = np.round(np.arange(-0.5, 0.501, 0.1), 2)


def crease_shape(crease, N):
    T = densify(np.asarray(crease, float), 20)
    s = arc_length(T)
    plane = fit_plane(T)
    z = (T - plane.centroid) @ plane.normal
    knots = np.linspace(0.0, s[-1], N + 2)
    pl = np.interp(s, knots, np.interp(knots, s, z))
    return {"out_of_plane_max_mm": float(np.abs(z).max()), "out_of_plane_rms_mm": float(np.sqrt(np.mean(z * z))),
            "piecewise_linear_residual_max_mm": float(np.abs(z - pl).max())}


def section_errors(sim, N, l, w, seed, tmp):
    A = scan_of_state(sim.vertices, sim.faces, sim.rest_vertices, sim.crease, N, w, l, spacing=0.6, noise=0.0,
                      rng=np.random.default_rng(seed))
    path = Path(tmp) / "scan.ply"
    trimesh.Trimesh(A.vertices, A.faces, process=False).export(path)
    seen = []
    original = scan.crease._smooth_along

    def spy(pts, half_width):
        seen.append(np.array(pts))
        return original(pts, half_width)

    scan.crease._smooth_along = spy
    out = io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
            code = main([str(path), "--N", str(N), "--w-mm", str(w), "--l-mm", str(l), "--json", "--quiet"])
    finally:
        scan.crease._smooth_along = original
    if code != 0:
        return {"exit": code, "n_sections": 0, "bins": []}
    T = densify(A.crease, 50)
    sT = arc_length(T)
    n = fit_plane(T).normal
    tan = np.gradient(T, axis=0)
    tan /= np.linalg.norm(tan, axis=1)[:, None]
    # the returned crease's sections: of the candidates finished (one _smooth_along call
    # each), the one nearest the crease analyze-scan reports
    reported = cKDTree(np.asarray(json.loads(out.getvalue())["crease_points"]))
    P = min(seen, key=lambda q: float(np.median(reported.query(q)[0])))
    d, k = cKDTree(T).query(P)
    e = P - T[k]
    side = e @ n
    inplane = np.einsum("ij,ij->i", e, np.cross(n, tan[k]))
    x = sT[k] / sT[-1] * (N + 1)
    phase = x - np.round(x)
    inner = (np.round(x) > 0) & (np.round(x) < N + 1)
    rows = []
    for lo, hi in zip(BINS[:-1], BINS[1:], strict=True):
        m = inner & (phase >= lo) & (phase < hi)
        if m.any():
            rows.append({"phase_w": [float(lo), float(hi)], "n": int(m.sum()),
                         "sideways_abs_mean_mm": float(np.mean(np.abs(side[m]))),
                         "inplane_mean_mm": float(np.mean(inplane[m])), "d_max_mm": float(d[m].max())})
    return {"exit": code, "n_sections": len(P), "bins": rows}


def main_():
    results = {"shapes": [], "sections": []}
    sims = {}
    for N, l, w, psi in STATES:
        sims[(N, l, w, psi)] = sim = truth_state(Pattern.from_mm_deg(N, l, w, psi0_deg=psi), "medium",
                                                    h_mm=w / 1.5)
        results["shapes"].append({"N": N, "l_mm": l, "w_mm": w, "psi0_deg": psi, **crease_shape(sim.crease, N)})
    with tempfile.TemporaryDirectory() as tmp:
        for (N, l, w, psi), seed in SCANNED:
            results["sections"].append({"N": N, "l_mm": l, "w_mm": w, "psi0_deg": psi, "seed": seed,
                                        **section_errors(sims[(N, l, w, psi)], N, l, w, seed, tmp)})
    OUT.mkdir(exist_ok=True)
    (OUT / "scan_crease_junctions.json").write_text(json.dumps(results, indent=1))
    lines = ["# Crease errors at the junctions", "", "`python benchmarks/scan_crease_junctions.py` (this file is "
             "its output).", "", "## The simulated states' true central creases", "",
             "| state | out of plane, max (mm) | rms (mm) | off a piecewise-linear fit with knots at the junctions, "
             "max (mm) |", "|---|---|---|---|"]
    for r in results["shapes"]:
        lines.append(f"| N={r['N']} l={r['l_mm']:g} w={r['w_mm']:g} Psi0={r['psi0_deg']:g} | "
                     f"{r['out_of_plane_max_mm']:.3f} | {r['out_of_plane_rms_mm']:.3f} | "
                     f"{r['piecewise_linear_residual_max_mm']:.3f} |")
    for r in results["sections"]:
        lines += ["", f"## Raw cross-sections, noise-free scan of N={r['N']} l={r['l_mm']:g} w={r['w_mm']:g} "
                      f"Psi0={r['psi0_deg']:g}, seed {r['seed']} (exit {r['exit']}, {r['n_sections']} sections)", "",
                  "| distance to the nearest junction (w) | sections | mean abs sideways error (mm) | "
                  "mean in-plane error (mm) | largest distance (mm) |", "|---|---|---|---|---|"]
        for b in r["bins"]:
            lines.append(f"| {b['phase_w'][0]:+.1f} .. {b['phase_w'][1]:+.1f} | {b['n']} | "
                         f"{b['sideways_abs_mean_mm']:.3f} | {b['inplane_mean_mm']:+.3f} | {b['d_max_mm']:.3f} |")
    (OUT / "scan_crease_junctions.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main_()
