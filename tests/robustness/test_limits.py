"""Limits: memory stays bounded on a 50-megapixel photo and a ~1M-vertex scan (the
bounds stated in the README), measured on child processes (peak RSS, getrusage)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np

from .conftest import RECORDS

ROOT = Path(__file__).resolve().parents[2]
PHOTO_BOUND_GIB = 3.0  # README: 2.2 GiB measured on 50 MP
SCAN_BOUND_GIB = 4.0  # README: 1.5 GiB measured on 0.94M vertices; issue 6 asks 8 GiB


def _child_peak(cmd) -> tuple[subprocess.CompletedProcess, float]:
    """Run cmd in a fresh child (via a wrapper that reports only its own child's peak)."""
    wrapper = ("import resource, subprocess, sys; r = subprocess.run(sys.argv[1:], capture_output=True, text=True);"
               "sys.stdout.write(r.stdout); sys.stderr.write(r.stderr);"
               "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, file=sys.stderr); sys.exit(r.returncode)")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    res = subprocess.run([sys.executable, "-c", wrapper, *cmd], capture_output=True, text=True, env=env, cwd=ROOT)
    peak_kib = int(res.stderr.strip().splitlines()[-1])
    return res, peak_kib / 2**20


def test_50_megapixel_photo_memory(tmp_path):
    from photo.synthetic import PhotoCase, make_photo_case

    img, truth = make_photo_case(PhotoCase(N=13, w_mm=14.3, arc_deg=85, R_over_l=2.2, width=8200, height=6150,
                                           noise=3, blur_px=2.0))
    p = tmp_path / "big50.png"
    cv2.imwrite(str(p), img, [cv2.IMWRITE_PNG_COMPRESSION, 1])
    del img
    res, gib = _child_peak([sys.executable, "-m", "photo.cli", str(p), "--N", "13", "--w-mm", "14.3", "--json"])
    assert res.returncode == 0, res.stderr[-500:]
    r = json.loads(res.stdout)
    assert abs(r["R_px"] / truth["R_px"] - 1) < 0.01
    assert gib < PHOTO_BOUND_GIB
    RECORDS.append({"command": "photo.cli", "category": "limits", "case": "50.4 MP PNG (8200 x 6150)",
                    "expected": "0", "exit": 0, "message": f"peak RSS {gib:.2f} GiB (bound {PHOTO_BOUND_GIB} GiB)",
                    "outcome": "pass"})


def test_1m_vertex_scan_memory(tmp_path):
    import trimesh

    from scan.synthetic import accordion_scan

    A = accordion_scan(R=150.0, N=19, w=12.0, l=50.0, spacing=0.16, noise=0.05, rng=np.random.default_rng(11))
    mesh = tmp_path / "accordion_1m.ply"
    trimesh.Trimesh(A.vertices, A.faces, process=False).export(mesh)
    n = len(A.vertices)
    del A
    res, gib = _child_peak([sys.executable, "-m", "scan.cli", str(mesh), "--json", "--N", "19", "--w-mm", "12",
                            "--l-mm", "50"])
    assert res.returncode == 0, res.stderr[-500:]
    assert abs(json.loads(res.stdout)["R_mm"] / 150.0 - 1) < 0.02
    assert gib < SCAN_BOUND_GIB
    RECORDS.append({"command": "scan.cli", "category": "limits", "case": f"{n} vertex scan", "expected": "0",
                    "exit": 0, "message": f"peak RSS {gib:.2f} GiB (bound {SCAN_BOUND_GIB} GiB)", "outcome": "pass"})


