"""Regenerate the synthetic sample data in this folder (deterministic, seeded).

    .venv/bin/python sample_data/generate.py

Everything here is SYNTHETIC: made by this script from idealised geometry and
from states of our own simulator, never measured.
Each data file has a ``*.truth.json`` beside it with the exact values it was built
from.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from accordion.results import to_jsonable
from accordion.synthetic import kinked_crease, rotation_matrix

HERE = Path(__file__).parent


def crease_points() -> None:
    """An idealised N = 13, w = 14.3 mm central crease (vertices on a circle, 6 deg
    per kink), sampled every ~0.24 mm with 0.02 mm noise, in a random 3D pose: the
    kind of polyline a scan or a simulation hands to the shared measurement."""
    rng = np.random.default_rng(2026)
    Rm = rotation_matrix([0.3, -0.5, 0.8], 0.7)
    c = kinked_crease(13, 14.3, math.radians(6.0), samples_per_segment=60, noise=0.02, dim=3,
                      rotation=Rm, offset=np.array([10.0, -5.0, 30.0]), rng=rng)
    np.savetxt(HERE / "crease_N13_ideal.csv", c.points, delimiter=",", fmt="%.5f",
               header="x_mm,y_mm,z_mm  (SYNTHETIC: sample_data/generate.py)", comments="")
    truth = {
        "synthetic": True,
        "generator": "sample_data/generate.py:crease_points",
        "N": c.N, "w_mm": c.w, "turning_angle_deg": math.degrees(c.phi),
        "R_vertex_mm": c.R_vertex,
        "R_dense_expected_mm": c.R_vertex * (1 - c.phi**2 / 12),
        "kappa_discrete_per_mm": c.kappa_discrete,
        "plane_normal": c.normal, "towards_free_edges": c.towards,
        "noise_mm": 0.02,
    }
    (HERE / "crease_N13_ideal.truth.json").write_text(json.dumps(to_jsonable(truth), indent=2) + "\n")


def photos() -> None:
    """Three side photos rendered from idealised accordions: an arch with a
    checkerboard (6x4 inner corners, 8 mm squares) beside it, a rolled bowl saved as
    JPEG, and a noisy, blurred N = 19 arch."""
    import cv2

    from photo.synthetic import PhotoCase, make_photo_case

    cases = {
        "photo_arch_N13_checkerboard.png": PhotoCase(N=13, w_mm=14.3, arc_deg=85, R_over_l=2.2, width=1600,
                                                     height=1200, noise=3.0, blur_px=1.2,
                                                     checkerboard=(6, 4, 8.0), seed=11),
        "photo_bowl_N9_rolled.jpg": PhotoCase(N=9, w_mm=20.0, arc_deg=60, R_over_l=3.0, bowl=True, width=1600,
                                              height=1200, noise=4.0, blur_px=1.5, roll_deg=6.0,
                                              jpeg_quality=90, seed=12),
        "photo_noisy_N19.png": PhotoCase(N=19, w_mm=10.0, arc_deg=110, R_over_l=1.5, width=1600,
                                         height=1200, noise=7.0, blur_px=2.0, seed=13),
    }
    for name, case in cases.items():
        img, truth = make_photo_case(case)
        path = HERE / name
        if path.suffix == ".jpg":
            cv2.imwrite(str(path), img, [cv2.IMWRITE_JPEG_QUALITY, 95])
        else:
            cv2.imwrite(str(path), img, [cv2.IMWRITE_PNG_COMPRESSION, 9])
        keep = {k: truth[k] for k in ("R_px", "R_mm", "px_per_mm", "turning_angles_deg", "N", "w_mm", "l_mm",
                                      "bowl", "crease_length_px")}
        keep.update({"synthetic": True, "generator": "sample_data/generate.py:photos",
                     "case": {k: getattr(case, k) for k in case.__dataclass_fields__}})
        (HERE / f"{path.stem}.truth.json").write_text(json.dumps(to_jsonable(keep), indent=2) + "\n")


def simulated_photo() -> None:
    """A side photo of a *simulated* state (N = 7, l = 80, w = 14.3 mm, Psi0 = 90 deg,
    coarse mesh) with mild barrel distortion (k1 = -0.02 of the longer side), plus the
    simulation's result.json and state.ply for compare-accordion."""
    import cv2

    from accordion.measure import measure_crease
    from accordion.pattern import Pattern
    from accordion.polyline import densify
    from compare.simulation import truth_state
    from photo.synthetic import Scene, SideCamera, render_side_photo, side_pose
    from sim.export import ply_bytes

    pat = Pattern.from_mm_deg(7, 80.0, 14.3)
    sim = truth_state(pat, "coarse")
    Rm, t = side_pose(sim.vertices, sim.crease)
    V, C = sim.vertices @ Rm.T + t, sim.crease @ Rm.T + t
    lo, hi = V[:, :2].min(axis=0), V[:, :2].max(axis=0)
    ppm = 0.6 * 1600 / (hi - lo).max()
    cam = SideCamera(width=1600, height=1200, px_per_mm=ppm, distance_mm=3000.0, center_mm=tuple((lo + hi) / 2),
                     k1=-0.02)
    m = measure_crease(C, N=7, w=14.3)
    img, truth = render_side_photo(V, sim.faces, densify(C, 20), m.to_input_frame(m.vertices_2d), cam,
                                   Scene(noise=2.5, blur_px=1.2, seed=21))
    cv2.imwrite(str(HERE / "photo_sim_N7_l80.png"), img, [cv2.IMWRITE_PNG_COMPRESSION, 9])
    keep = {k: truth[k] for k in ("R_px", "R_mm", "px_per_mm", "turning_angles_deg", "crease_length_px")}
    keep.update({"synthetic": True, "generator": "sample_data/generate.py:simulated_photo", "N": 7, "l_mm": 80.0,
                 "w_mm": 14.3, "psi0_deg": 90.0, "k1": -0.02, "simulated_R_mm": sim.summary["R_mm"],
                 "note": "R_px/R_mm: undistorted truth; the image carries barrel distortion k1 = -0.02"})
    (HERE / "photo_sim_N7_l80.truth.json").write_text(json.dumps(to_jsonable(keep), indent=2) + "\n")
    (HERE / "photo_sim_N7_l80.pattern.json").write_text(json.dumps({"N": 7, "l_mm": 80.0, "w_mm": 14.3,
                                                                      "t_mm": 0.1}, indent=2) + "\n")
    simdir = HERE / "sim_N7_l80"
    simdir.mkdir(exist_ok=True)
    (simdir / "result.json").write_text(json.dumps(to_jsonable(sim.summary), indent=1) + "\n")
    (simdir / "state.ply").write_bytes(ply_bytes(sim.vertices, sim.faces, sim.mean_curvature))


if __name__ == "__main__":
    crease_points()
    photos()
    simulated_photo()
