"""Lens calibration (calibrate-camera) and undistortion (analyze-photo --camera)."""

import json
import math

import cv2
import numpy as np
import pytest

from accordion.synthetic import rotation_matrix
from photo.analyze import PhotoOptions, analyze_photo
from photo.camera import calibrate, load_camera, undistort
from photo.cli import main_calibrate
from photo.io import as_grey
from photo.synthetic import PhotoCase, SideCamera, make_photo_case, render_checkerboard_view

K1 = -0.08  # barrel distortion of the generator (normalised by the image's longer side)


@pytest.fixture(scope="module")
def board_views():
    cam = SideCamera(width=1200, height=900, px_per_mm=6.0, distance_mm=600.0, k1=K1)
    rng = np.random.default_rng(0)
    views = []
    for i in range(10):
        Rm = rotation_matrix(rng.normal(size=3), math.radians(rng.uniform(15, 35)))
        off = np.array([rng.uniform(-40, 40), rng.uniform(-30, 30), rng.uniform(-60, 60)])
        views.append(render_checkerboard_view(9, 6, 12.0, Rm, off, cam, seed=i))
    return views


def test_calibration_recovers_a_consistent_model(board_views):
    cam = calibrate([v / 255.0 for v in board_views], 9, 6, 12.0)
    assert cam.n_images >= 8
    assert cam.rms_px < 0.5
    # f = px_per_mm * distance = 3600 px in the generator
    assert cam.camera_matrix[0, 0] == pytest.approx(3600, rel=0.05)
    assert cam.dist_coeffs[0] < 0  # barrel


def test_undistortion_restores_R(board_views, tmp_path, capsys):
    files = []
    for i, v in enumerate(board_views):
        p = tmp_path / f"board{i}.png"
        cv2.imwrite(str(p), v)
        files.append(str(p))
    out = tmp_path / "cal"
    assert main_calibrate([*files, "--checkerboard", "9x6:12", "--out", str(out), "--quiet"]) == 0
    capsys.readouterr()
    cam = load_camera(out / "camera.json")
    # An accordion near the corner, where distortion matters most.
    case = PhotoCase(N=13, w_mm=14.3, arc_deg=80, R_over_l=2.0, width=1200, height=900, fill=0.55,
                     k1=K1, noise=1.0, blur_px=1.0, seed=2)
    img, truth = make_photo_case(case)
    g = as_grey(img)
    raw = analyze_photo(g, PhotoOptions(N=13, w_mm=14.3))
    fixed = analyze_photo(undistort(g, cam), PhotoOptions(N=13, w_mm=14.3))
    e_raw = abs(raw.measurement.R / truth["R_px"] - 1)
    e_fix = abs(fixed.measurement.R / truth["R_px"] - 1)
    assert e_fix < 0.01
    assert e_fix < e_raw


def test_camera_file_is_validated(tmp_path):
    p = tmp_path / "cam.json"
    p.write_text(json.dumps({"camera_matrix": [[1, 0], [0, 1]], "dist_coeffs": [0, 0, 0, 0, 0],
                             "image_size": [10, 10]}))
    with pytest.raises(ValueError, match="3x3"):
        load_camera(p)
    p.write_text("{not json")
    with pytest.raises(ValueError):
        load_camera(p)


def test_calibrate_cli_refuses_without_boards(tmp_path, capsys):
    p = tmp_path / "blank.png"
    cv2.imwrite(str(p), np.full((300, 400), 120, np.uint8))
    code = main_calibrate([str(p), str(p), str(p), "--checkerboard", "9x6:12"])
    err = capsys.readouterr().err
    assert code == 3 and "found in 0 of 3" in err
