"""Every command through bad input: the documented exit code, one error: line, no
traceback, no hang, inputs never modified."""

from __future__ import annotations

import math
import struct
import zlib

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from accordion.measure_cli import main as measure_main
from photo.cli import main as photo_main
from photo.cli import main_calibrate

from .conftest import run_cli

SETTINGS = dict(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


# ------------------------------------------------------------------ images
def _png_header(w: int, h: int) -> bytes:
    ihdr = struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0)
    chunk = b"IHDR" + ihdr
    return b"\x89PNG\r\n\x1a\n" + struct.pack(">I", 13) + chunk + struct.pack(">I", zlib.crc32(chunk))


@pytest.mark.parametrize("kind,content", [
    ("missing file", None),
    ("empty file", b""),
    ("text file named .png", b"hello, not an image\n"),
    ("truncated PNG", b"\x89PNG\r\n\x1a\n\x00\x00\x00\x0dIHDR"),
    ("PNG header only, huge dimension", None),
    ("corrupted JPEG", b"\xff\xd8\xff\xe0" + bytes(range(256)) * 4),
])
def test_photo_unreadable(tmp_path, kind, content):
    p = tmp_path / ("img.jpg" if "JPEG" in kind else "img.png")
    if kind == "PNG header only, huge dimension":
        p.write_bytes(_png_header(60000, 60000))
    elif content is not None:
        p.write_bytes(content)
    run_cli(photo_main, [p], [p] if p.exists() else [], category="bad input", case=f"image: {kind}",
            expect={2})


@settings(**SETTINGS)
@given(data=st.binary(min_size=0, max_size=2048))
def test_photo_random_bytes(tmp_path, data):
    p = tmp_path / "random.png"
    p.write_bytes(data)
    run_cli(photo_main, [p], [p], category="bad input", case="image: random bytes (hypothesis)", expect={2, 3})


@pytest.mark.parametrize("kind,img", [
    ("uniform grey", np.full((400, 600), 128, np.uint8)),
    ("pure noise", np.random.default_rng(0).integers(0, 256, (400, 600), dtype=np.uint8)),
    ("single pixel", np.zeros((1, 1), np.uint8)),
    ("one row", np.zeros((1, 5000), np.uint8)),
])
def test_photo_no_sheet(tmp_path, kind, img):
    p = tmp_path / "x.png"
    cv2.imwrite(str(p), img)
    run_cli(photo_main, [p], [p], category="bad input", case=f"image: {kind}", expect={3})


@pytest.mark.parametrize("flags,case", [
    (["--N", "0"], "--N 0"), (["--N", "-3"], "--N negative"), (["--w-mm", "-1", "--N", "3"], "negative length"),
    (["--px-per-mm", "nan"], "--px-per-mm nan"), (["--px-per-mm", "inf"], "--px-per-mm inf"),
    (["--checkerboard", "1x1:0"], "degenerate checkerboard"), (["--up-deg", "nan"], "--up-deg nan"),
    (["--w-mm", "10"], "--w-mm without --N"), (["--l-mm", "1e400"], "--l-mm overflow"),
])
def test_photo_bad_flags(tmp_path, flags, case):
    p = tmp_path / "x.png"
    cv2.imwrite(str(p), np.full((50, 50), 100, np.uint8))
    run_cli(photo_main, [p, *flags], [p], category="invalid values", case=f"analyze-photo {case}", expect={2})


def test_calibrate_no_images_found(tmp_path):
    p = tmp_path / "x.png"
    cv2.imwrite(str(p), np.full((50, 50), 100, np.uint8))
    run_cli(main_calibrate, [p, "--checkerboard", "9x6:10"], [p], category="bad input",
            case="calibrate-camera: no board", expect={3})
    run_cli(main_calibrate, [p, "--checkerboard", "9x6"], [p], category="invalid values",
            case="calibrate-camera: malformed --checkerboard", expect={2})


# ------------------------------------------------------------------ point files
@pytest.mark.parametrize("kind,text", [
    ("empty", ""), ("header only", "x,y\n"), ("one point", "1,2\n"), ("two points", "1,2\n3,4\n"),
    ("NaN coordinate", "0,0\n1,nan\n2,0\n3,1\n"), ("inf coordinate", "0,0\n1,inf\n2,0\n3,1\n"),
    ("four columns", "1,2,3,4\n5,6,7,8\n9,1,2,3\n"), ("words", "a,b\nc,d\n"),
    ("all points identical", "1,1\n1,1\n1,1\n1,1\n"),
])
def test_measure_bad_points(tmp_path, kind, text):
    p = tmp_path / "pts.csv"
    p.write_text(text)
    expect = {3} if kind == "all points identical" else {2}
    run_cli(measure_main, [p], [p], category="bad input", case=f"points: {kind}", expect=expect)


@settings(**SETTINGS)
@given(pts=st.lists(st.tuples(st.floats(allow_nan=True, allow_infinity=True, width=32),
                              st.floats(allow_nan=True, allow_infinity=True, width=32)), min_size=0, max_size=40))
def test_measure_random_points(tmp_path, pts):
    p = tmp_path / "pts.csv"
    p.write_text("\n".join(f"{a!r},{b!r}" for a, b in pts))
    finite = all(math.isfinite(a) and math.isfinite(b) for a, b in pts)
    run_cli(measure_main, [p], [p], category="bad input", case="points: random floats incl. NaN/inf (hypothesis)",
            expect={0, 2, 3} if finite else {2})


@settings(**SETTINGS)
@given(data=st.binary(max_size=1024))
def test_measure_random_bytes(tmp_path, data):
    for suffix in (".csv", ".npy", ".json"):
        p = tmp_path / f"pts{suffix}"
        p.write_bytes(data)
        run_cli(measure_main, [p], [p], category="bad input", case=f"points: random bytes as {suffix} (hypothesis)",
                expect={2} if suffix != ".csv" else {2, 3})


def test_npy_pickle_refused(tmp_path):
    """Untrusted files: a .npy holding a pickled object is refused, never unpickled."""
    p = tmp_path / "evil.npy"
    np.save(p, np.array([{"a": 1}], dtype=object), allow_pickle=True)
    run_cli(measure_main, [p], [p], category="untrusted files", case="points: pickled .npy", expect={2})


# ------------------------------------------------------------------ --out
def _pts(tmp_path):
    from accordion.synthetic import kinked_crease

    c = kinked_crease(5, 10.0, math.radians(8))
    p = tmp_path / "c.csv"
    np.savetxt(p, c.points, delimiter=",")
    return p


def test_out_is_a_file(tmp_path):
    p = _pts(tmp_path)
    f = tmp_path / "file.txt"
    f.write_text("mine")
    run_cli(measure_main, [p, "--out", f], [p, f], category="output", case="--out is an existing file", expect={2})


def test_out_foreign_file_kept(tmp_path):
    p = _pts(tmp_path)
    d = tmp_path / "res"
    d.mkdir()
    (d / "result.json").write_text("precious")
    run_cli(measure_main, [p, "--out", d], [p, d / "result.json"], category="output",
            case="--out holds a file creaselab did not write", expect={2})


def test_out_under_a_file(tmp_path):
    p = _pts(tmp_path)
    f = tmp_path / "file.txt"
    f.write_text("x")
    run_cli(measure_main, [p, "--out", f / "sub"], [p, f], category="output", case="--out below a file",
            expect={2})
