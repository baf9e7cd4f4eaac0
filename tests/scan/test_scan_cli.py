"""analyze-scan end to end: the conventions' JSON, curvature.ply/png, exit codes."""

import json
import math

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree

from scan.cli import main
from scan.surfaces import sphere


def _run(argv, capsys):
    code = main(argv)
    cap = capsys.readouterr()
    return code, cap.out, cap.err


KEYS = ["n_vertices", "R_mm", "plane_normal", "crease_points", "vertices", "turning_angles_deg",
        "kappa_discrete_per_mm", "curvature", "regime", "warnings", "elapsed_s"]


def test_accordion_scan(accordion_ply, tmp_path, capsys):
    path, A = accordion_ply
    out = tmp_path / "out"
    code, stdout, err = _run([str(path), "--json", "--out", str(out), "--N", "9", "--w-mm", "10",
                              "--l-mm", "30"], capsys)
    assert code == 0, err
    d = json.loads(stdout)
    for k in KEYS:
        assert k in d
    assert set(d["curvature"]) >= {"convention", "filter_scale", "median_H_per_mm", "p95_abs_H_per_mm"}
    assert d["curvature"]["filter_scale"] == 10
    assert d["n_vertices"] == len(A.vertices)
    # issue 6: R within 2% of the truth, crease within 0.3 mm of the true crease
    assert abs(d["R_mm"] / A.R - 1) < 0.02
    P = np.array(d["crease_points"])
    assert cKDTree(A.crease).query(P)[0].max() < 0.3
    assert len(d["turning_angles_deg"]) == 9 and d["kappa_discrete_per_mm"] > 0
    # measured from the shape (tests/scan/test_regime.py), not from l/w: the paper's rule
    # says II for l = 3 w, this surface's faces twist nearly uniformly
    assert d["regime"] == "I" and d["regime_evidence"]["twist_contrast"] < 1.5
    assert d["regime_predicted"] == "II" and d["l_over_w"] == 3.0
    ply = trimesh.load(out / "curvature.ply", process=False)
    assert len(ply.vertices) == len(A.vertices) and len(ply.faces) == len(A.faces)
    props = ply.metadata["_ply_raw"]["vertex"]["data"]
    H = np.asarray(props["mean_curvature"], float)
    assert np.isnan(H).sum() == d["n_vertices"] - d["n_vertices_used"] > 0  # removed outliers are NaN
    assert np.isnan(H[A.is_outlier]).mean() > 0.6
    for name in ("gaussian_curvature", "k1", "k2", "red", "green", "blue"):
        assert name in props.dtype.names
    assert (out / "curvature.png").stat().st_size > 10_000


def test_sphere_has_no_crease_unless_curvature_only(tmp_path, capsys):
    S = sphere(R=40.0, n=20000)
    p = tmp_path / "sphere.obj"
    trimesh.Trimesh(S.vertices, S.faces, process=False).export(p)
    code, stdout, err = _run([str(p), "--json"], capsys)
    assert code == 3
    errors = [line for line in err.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "--curvature-only" in errors[0]
    assert json.loads(stdout)["exit_code"] == 3
    code, stdout, err = _run([str(p), "--json", "--curvature-only", "--filter-scale", "5"], capsys)
    assert code == 0, err
    d = json.loads(stdout)
    assert math.isclose(d["curvature"]["median_H_per_mm"], 1 / 40.0, rel_tol=1e-6)
    assert d["curvature"]["filter_scale"] == 5 and d["R_mm"] is None and d["crease_points"] == []


def test_support_mm_is_reported(tmp_path, capsys):
    S = sphere(R=40.0, n=5000)
    p = tmp_path / "s.ply"
    trimesh.Trimesh(S.vertices, S.faces, process=False).export(p)
    code, stdout, err = _run([str(p), "--json", "--curvature-only", "--support-mm", "9"], capsys)
    assert code == 0, err
    c = json.loads(stdout)["curvature"]
    assert c["support_mm"] == pytest.approx(9.0) and c["filter_scale"] is None


@pytest.mark.parametrize("content", [b"", b"ply\nformat ascii 1.0\nelement vertex 10\n", b"not a mesh\n"])
def test_bad_input_exits_2(tmp_path, capsys, content):
    p = tmp_path / "bad.ply"
    p.write_bytes(content)
    code, stdout, err = _run([str(p)], capsys)
    assert code == 2
    assert err.strip().splitlines()[-1].startswith("error:") and "Traceback" not in err


def test_nan_only_exits_2(tmp_path, capsys):
    p = tmp_path / "nan.ply"
    p.write_text("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                 "property float z\nend_header\nnan nan nan\nnan nan nan\nnan nan nan\n")
    code, _, err = _run([str(p), "--curvature-only"], capsys)
    assert code == 2 and err.strip().splitlines()[-1].startswith("error:")


def test_bad_flag_exits_2(accordion_ply, capsys):
    code, _, err = _run([str(accordion_ply[0]), "--filter-scale", "-3"], capsys)
    assert code == 2 and err.strip().splitlines()[-1].startswith("error:")


def test_point_cloud_accordion(tmp_path, capsys):
    from scan.synthetic import accordion_scan

    A = accordion_scan(rng=np.random.default_rng(2))
    p = tmp_path / "cloud.ply"
    trimesh.PointCloud(A.vertices).export(p)
    code, stdout, err = _run([str(p), "--json", "--N", "9", "--w-mm", "10"], capsys)
    assert code == 0, err
    d = json.loads(stdout)
    assert abs(d["R_mm"] / A.R - 1) < 0.02
    assert cKDTree(A.crease).query(np.array(d["crease_points"]))[0].max() < 0.3
