"""analyze-scan through bad meshes (property-based included)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from scan.cli import main as scan_main

from .conftest import run_cli

SETTINGS = dict(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def _ply_ascii(V, F=()):
    head = ["ply", "format ascii 1.0", f"element vertex {len(V)}", "property float x", "property float y",
            "property float z"]
    if len(F):
        head += [f"element face {len(F)}", "property list uchar int vertex_indices"]
    body = [" ".join(repr(float(c)) for c in v) for v in V] + [f"3 {a} {b} {c}" for a, b, c in F]
    return ("\n".join(head + ["end_header", *body]) + "\n").encode()


@pytest.mark.parametrize("name,content,case", [
    ("m.ply", None, "missing file"), ("m.ply", b"", "empty file"),
    ("m.ply", b"ply\nformat ascii 1.0\n", "truncated header"),
    ("m.stl", b"solid x\nfacet normal 0 0 1\n", "truncated STL"), ("m.obj", b"this is not an obj\n", "not an OBJ"),
    ("m.ply", _ply_ascii(np.full((30, 3), np.nan)), "NaN-only vertices"),
    ("m.ply", _ply_ascii(np.zeros((1, 3))), "a single point"),
    ("m.txt", b"1 2 3\n", "unsupported format"),
])
def test_scan_unreadable(tmp_path, name, content, case):
    p = tmp_path / name
    if content is not None:
        p.write_bytes(content)
    run_cli(scan_main, [p], [p] if p.exists() else [], category="bad input", case=f"mesh: {case}", expect={2})


def test_scan_degenerate_faces_and_flat_plane(tmp_path):
    g = np.stack(np.meshgrid(np.linspace(0, 20, 40), np.linspace(0, 20, 40)), -1).reshape(-1, 2)
    V = np.column_stack([g, np.zeros(len(g))])
    F = [(i, i, i + 1) for i in range(0, 30)]  # degenerate only
    p = tmp_path / "flat.ply"
    p.write_bytes(_ply_ascii(V, F))
    run_cli(scan_main, [p], [p], category="bad input", case="mesh: flat plane with degenerate faces (no crease)",
            expect={2, 3})


@settings(**SETTINGS)
@given(data=st.binary(max_size=2048), suffix=st.sampled_from([".ply", ".stl", ".obj"]))
def test_scan_random_bytes(tmp_path, data, suffix):
    p = tmp_path / f"r{suffix}"
    p.write_bytes(data)
    run_cli(scan_main, [p], [p], category="bad input", case=f"mesh: random bytes as {suffix} (hypothesis)",
            expect={2, 3})


@settings(**SETTINGS)
@given(n=st.integers(0, 12),
       header=st.sampled_from(["ply\nformat ascii 1.0\n", "ply\nformat binary_little_endian 1.0\n",
                               "ply\nformat ascii 9.9\n"]),
       count=st.integers(-5, 10**12))
def test_scan_random_ply_headers(tmp_path, n, header, count):
    p = tmp_path / "h.ply"
    p.write_bytes((header + f"element vertex {count}\nproperty float x\nproperty float y\nproperty float z\n"
                   "end_header\n" + "0 0 0\n" * n).encode())
    run_cli(scan_main, [p], [p], category="bad input", case="mesh: random PLY header / vertex count (hypothesis)",
            expect={2, 3})


def test_scan_bad_flags(tmp_path):
    p = tmp_path / "m.ply"
    p.write_bytes(_ply_ascii(np.random.default_rng(0).normal(size=(50, 3))))
    for flags, case in ((["--filter-scale", "0"], "--filter-scale 0"), (["--support-mm", "-1"], "negative support"),
                        (["--N", "0"], "--N 0")):
        run_cli(scan_main, [p, *flags], [p], category="invalid values", case=f"analyze-scan {case}", expect={2})


def test_scan_inf_and_nan_coordinates_mixed(tmp_path):
    rng = np.random.default_rng(1)
    V = rng.normal(size=(200, 3))
    V[::7, 0] = np.inf
    V[::11, 1] = np.nan
    p = tmp_path / "mixed.ply"
    p.write_bytes(_ply_ascii(V))
    run_cli(scan_main, [p], [p], category="bad input", case="mesh: inf and NaN coordinates among valid points",
            expect={2, 3})
