"""Closed loop: simulate a pattern at a rest angle the test picks, photograph the state
with the sample-data renderer, analyse the photo, and let compare-accordion --fit-psi0
recover that rest angle against simulations of the same pattern.

Mesh: a graded shell with elements w/1.5 (``--h-mm 9.53``), where R(Psi0) is monotone
(measured for N = 5, l = 30, w = 14.3 mm: 56, 59, 95, 197, 569 mm at 90..170 deg); the
coarse N5B8-like mesh is path dependent and not monotone, so it cannot be inverted.
"""

import json

import cv2
import pytest

from accordion.measure import measure_crease
from accordion.pattern import Pattern
from accordion.polyline import densify
from compare.cli import main
from compare.simulation import run_simulation
from photo.synthetic import Scene, SideCamera, render_side_photo, side_pose

H_MM = 14.3 / 1.5
PSI_TRUE = 120.0
PATTERN_ARGS = ["--N", "5", "--l-mm", "30", "--w-mm", "14.3", "--h-mm", str(H_MM)]


def fit_psi0(experiment, capsys, extra=()):
    """compare-accordion --fit-psi0 on one experiment; asserts the issue's 3 deg."""
    code = main([str(experiment), *PATTERN_ARGS, "--fit-psi0", "--psi0-range", "80,175", "--json", "--quiet",
                 *extra])
    o, e = capsys.readouterr()
    assert code == 0, e
    r = json.loads(o)
    assert r["psi0_eff_deg"] == pytest.approx(PSI_TRUE, abs=3.0)
    lo_ci, hi_ci = r["psi0_eff_ci95_deg"]
    assert lo_ci <= r["psi0_eff_deg"] <= hi_ci
    return r


def test_fit_psi0_recovers_the_rest_angle_from_a_photo(tmp_path, capsys):
    pat = Pattern.from_mm_deg(5, 30.0, 14.3, psi0_deg=PSI_TRUE)
    sim = run_simulation(pat, "medium", h_mm=H_MM)
    assert sim is not None
    Rm, t = side_pose(sim.vertices, sim.crease)
    V, C = sim.vertices @ Rm.T + t, sim.crease @ Rm.T + t
    lo, hi = V[:, :2].min(axis=0), V[:, :2].max(axis=0)
    ppm = 0.6 * 1600 / (hi - lo).max()
    cam = SideCamera(width=1600, height=1200, px_per_mm=ppm, distance_mm=3000.0, center_mm=tuple((lo + hi) / 2))
    m = measure_crease(C, N=5, w=14.3)
    img, _ = render_side_photo(V, sim.faces, densify(C, 20), m.to_input_frame(m.vertices_2d), cam, Scene(seed=5))
    photo = tmp_path / "loop.png"
    cv2.imwrite(str(photo), img)
    fit_psi0(photo, capsys, ["--px-per-mm", str(ppm), "--out", str(tmp_path / "rep")])
    assert (tmp_path / "rep" / "psi0_fit.png").is_file()


def test_fit_psi0_recovers_the_rest_angle_from_a_scan(tmp_path, capsys):
    """The scan half of the loop: the same state sampled as a structured-light scan (0.6 mm
    grid, 0.1 mm noise, holes, outliers, random pose), analysed by analyze-scan inside
    compare-accordion, Psi0 fitted against simulations of the same pattern.  Measured:
    analyze-scan's R is within 0.5% of the simulation's on this seed
    (benchmarks/results/scan_crease.md), Psi0_eff 120.33 deg, and the scan's regime (I,
    twist contrast 1.65) is the simulation's at that rest angle.  The simulation is not
    smooth in Psi0 there (docs/sim.md): at 120.16 deg it lands in a state with contrast
    2.13 (II) and R 87.9 mm, at 120.5 deg 1.76 (I) and 89.1 mm, at 120.81 deg 97.4 mm; a
    fit that ends next to 120.16 would report a different simulated regime."""
    import numpy as np
    import trimesh

    from scan.synthetic import scan_of_state

    pat = Pattern.from_mm_deg(5, 30.0, 14.3, psi0_deg=PSI_TRUE)
    sim = run_simulation(pat, "medium", h_mm=H_MM)
    assert sim is not None
    A = scan_of_state(sim.vertices, sim.faces, sim.rest_vertices, sim.crease, 5, 14.3, 30.0,
                      spacing=0.6, noise=0.1, rng=np.random.default_rng(1))
    path = tmp_path / "loop.ply"
    trimesh.Trimesh(A.vertices, A.faces, process=False).export(path)
    r = fit_psi0(path, capsys)
    # the regime half of the loop: measured on the scan, and on the simulation at the
    # fitted rest angle (the one at the default 90 deg is another state: measured II)
    assert r["regime_exp"] == "I"
    assert r["regime_sim_at_psi0_eff"] == "I"
    assert abs(r["regime_sim_at_psi0_eff_from_deg"] - r["psi0_eff_deg"]) < 1.0
    assert r["regimes_agree_at_psi0_eff"] is True
    # and the numbers they were decided on, side by side (the simulation beside is the
    # one at --psi0-deg 90)
    assert r["twist_contrast_exp"] == pytest.approx(sim.summary["regime_evidence"]["twist_contrast"], rel=0.15)
    lo, hi = r["twist_contrast_exp_ci95"]
    assert lo < r["twist_contrast_exp"] < hi < 2.0
    assert r["twist_contrast_sim"] is not None and r["edge_out_of_plane_sim"] is not None
