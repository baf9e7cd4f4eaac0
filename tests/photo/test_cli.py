"""analyze-photo and calibrate-camera through their command lines."""

import csv
import hashlib
import json

import cv2
import numpy as np
import pytest
from PIL import Image

from photo.cli import main
from photo.synthetic import PhotoCase, make_photo_case


@pytest.fixture(scope="module")
def photo_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("photos")
    case = PhotoCase(N=13, w_mm=14.3, arc_deg=80, R_over_l=2.0, width=1200, height=900,
                     checkerboard=(6, 4, 8.0), seed=5)
    img, truth = make_photo_case(case)
    p = d / "arch.png"
    cv2.imwrite(str(p), img)
    return d, p, case, truth


def _run(argv, capsys):
    code = main([str(a) for a in argv])
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def test_json_keys_scale_and_files(photo_files, capsys, tmp_path):
    d, p, case, truth = photo_files
    before = hashlib.sha256(p.read_bytes()).hexdigest()
    out = tmp_path / "res"
    code, o, e = _run([p, "--N", 13, "--w-mm", 14.3, "--checkerboard", "6x4:8", "--json", "--out", out], capsys)
    assert code == 0, e
    r = json.loads(o)
    for k in ("R_px", "R_mm", "px_per_mm", "scale_source", "crease_px", "vertices_px", "turning_angles_deg",
              "kappa_discrete_per_mm", "arc_angle_deg", "fit_rms_px", "R_mm_ci95", "warnings", "elapsed_s",
              "curvature_per_mm", "curvature_profile"):
        assert k in r
    assert r["scale_source"] == "checkerboard"
    assert r["px_per_mm"] == pytest.approx(truth["px_per_mm"], rel=0.005)
    assert r["R_mm"] == pytest.approx(truth["R_mm"], rel=0.01)
    assert r["R_mm_ci95"][0] <= r["R_mm"] <= r["R_mm_ci95"][1]
    assert len(r["vertices_px"]) == 13 and r["curvature_per_mm"] > 0
    assert (out / "overlay.png").stat().st_size > 10_000 and (out / "result.json").is_file()
    assert (out / "profile.png").is_file()
    assert hashlib.sha256(p.read_bytes()).hexdigest() == before


def test_pattern_length_scale(photo_files, capsys):
    d, p, case, truth = photo_files
    code, o, e = _run([p, "--N", 13, "--w-mm", 14.3, "--json"], capsys)
    r = json.loads(o)
    assert code == 0 and r["scale_source"] == "pattern-length"
    # the crease is measured corner to corner: within 1% of (N+1) w
    assert r["px_per_mm"] == pytest.approx(truth["px_per_mm"], rel=0.01)


def test_given_scale_and_exif_orientation(photo_files, capsys, tmp_path):
    d, p, case, truth = photo_files
    img = Image.open(p)
    rot = tmp_path / "rotated.jpg"
    # store the picture rotated by 90 deg with an EXIF tag saying "rotate back" (6 = 270 CW)
    exif = Image.Exif()
    exif[0x0112] = 6
    img.transpose(Image.Transpose.ROTATE_90).save(rot, quality=95, exif=exif)
    code, o, e = _run([rot, "--px-per-mm", truth["px_per_mm"], "--N", 13, "--json"], capsys)
    assert code == 0, e
    r = json.loads(o)
    assert r["exif_rotated"] and r["scale_source"] == "given"
    assert r["R_mm"] == pytest.approx(truth["R_mm"], rel=0.01)


def test_16bit_png(tmp_path, capsys):
    case = PhotoCase(width=1000, height=750, bit_depth=16, seed=6)
    img, truth = make_photo_case(case)
    p = tmp_path / "deep.png"
    cv2.imwrite(str(p), img)
    code, o, e = _run([p, "--N", case.N, "--json"], capsys)
    assert code == 0, e
    r = json.loads(o)
    assert r["bit_depth"] == 16 and r["R_px"] == pytest.approx(truth["R_px"], rel=0.01)


def test_batch_csv_and_exit_code(photo_files, capsys, tmp_path):
    d, p, case, truth = photo_files
    noise = tmp_path / "noise.png"
    cv2.imwrite(str(noise), np.random.default_rng(0).integers(0, 255, (400, 500), dtype=np.uint8))
    out = tmp_path / "batch"
    code, o, e = _run([p, noise, "--N", 13, "--out", out, "--json"], capsys)
    lines = e.strip().splitlines()  # progress lines, then exactly one error line
    assert code == 3 and lines[-1].startswith("error:") and sum(x.startswith("error:") for x in lines) == 1
    r = json.loads(o)
    assert r["n_images"] == 2 and r["n_failed"] == 1
    with open(out / "results.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [x["status"] for x in rows] == ["ok", "failed"]
    assert float(rows[0]["R_px"]) == pytest.approx(truth["R_px"], rel=0.01)


@pytest.mark.parametrize("content", [b"", b"not an image", b"\x89PNG\r\n\x1a\n\x00\x00"])
def test_unreadable_exit_2(tmp_path, capsys, content):
    p = tmp_path / "bad.png"
    p.write_bytes(content)
    code, o, e = _run([p, "--json"], capsys)
    assert code == 2 and e.startswith("error:") and "Traceback" not in e
    assert json.loads(o)["exit_code"] == 2


def test_missing_file_and_bad_flags(tmp_path, capsys):
    assert _run([tmp_path / "nope.png"], capsys)[0] == 2
    assert _run([tmp_path / "nope.png", "--checkerboard", "6by4"], capsys)[0] == 2
    assert _run([tmp_path / "nope.png", "--px-per-mm", "-1"], capsys)[0] == 2


def test_noise_image_exit_3(tmp_path, capsys):
    p = tmp_path / "noise.png"
    cv2.imwrite(str(p), np.random.default_rng(1).integers(0, 255, (300, 400), dtype=np.uint8))
    code, o, e = _run([p], capsys)
    assert code == 3 and e.startswith("error:")


@pytest.mark.parametrize("shape", [(1, 1), (2, 5), (8, 8)])
def test_tiny_image_gets_only_its_error_line(tmp_path, capsys, shape):
    """A 1 x 1 image printed two numpy RuntimeWarnings (the noise estimate's mean of an
    empty interior) before its error line; with warnings as errors it became 'internal
    error'."""
    import warnings

    p = tmp_path / "tiny.png"
    cv2.imwrite(str(p), np.full(shape, 128, np.uint8))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        code, o, e = _run([p, "--json"], capsys)
    assert code == 3
    assert e.strip().splitlines()[-1] == f"error: tiny.png: image of shape {shape} is too small to hold a sheet"
    assert json.loads(o)["exit_code"] == 3


def test_rotated_90_with_up_deg_and_tiff(photo_files, capsys, tmp_path):
    d, p, case, truth = photo_files
    img = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
    rot = np.ascontiguousarray(np.rot90(img, k=-1))  # clockwise: the crease now faces image right
    t = tmp_path / "rot.tif"
    Image.fromarray(rot.astype(np.uint16) * 257).save(t)  # 16-bit TIFF
    code, o, e = _run([t, "--N", 13, "--w-mm", 14.3, "--up-deg", 0, "--json"], capsys)
    assert code == 0, e
    r = json.loads(o)
    assert r["bit_depth"] == 16
    assert r["R_px"] == pytest.approx(truth["R_px"], rel=0.01)
    assert r["curvature_per_px"] > 0


def test_an_N_the_crease_cannot_hold_is_refused_not_scaled(photo_files, capsys):
    """Outside check (2026-12-13): --N 1000 left the vertex split failing, yet its (N+1) w
    gave the pattern-length scale: R_mm 7203 for ~100, exit 0.  Now exit 3."""
    d, p, case, truth = photo_files
    code, out, err = _run([p, "--N", "1000", "--w-mm", "14.3", "--json"], capsys)
    assert code == 3
    assert "N + 1 = 1001 straight pieces" in json.loads(out)["error"]
    code, out, err = _run([p, "--N", case.N, "--w-mm", case.w_mm, "--json"], capsys)
    assert code == 0 and json.loads(out)["scale_source"] == "pattern-length"


def test_a_checkerboard_count_opencv_cannot_take_exits_2(photo_files, capsys):
    d, p, case, truth = photo_files
    code, out, err = _run([p, "--checkerboard", "99999999999x4:8", "--json"], capsys)
    assert code == 2 and "inner corners" in json.loads(out)["error"]


def test_a_foreign_result_json_is_refused_before_any_file_is_written(photo_files, capsys, tmp_path):
    """Outside check (2026-12-13): exit 2 'result.json exists and was not written by
    creaselab', but overlay.png, profile.png and the manifest were already in the folder."""
    _, p, case, _ = photo_files
    d = tmp_path / "d"
    d.mkdir()
    (d / "result.json").write_text("{}")
    code, o, e = _run([p, "--N", case.N, "--w-mm", case.w_mm, "--out", d, "--json"], capsys)
    assert code == 2 and "result.json" in e
    assert sorted(x.name for x in d.iterdir()) == ["result.json"]
    assert (d / "result.json").read_text() == "{}"
