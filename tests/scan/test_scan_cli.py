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
    # with faces "4 mm wide" the support (~10 mm) is most of a face: the crease is traced
    # again at smaller supports before the refusal, which says so
    code, stdout, err = _run([str(p), "--json", "--N", "13", "--w-mm", "4"], capsys)
    assert code == 3
    assert "tracing again at 2.2 and 1.8 mm found no crease either" in json.loads(stdout)["error"]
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


@pytest.mark.parametrize("seed", [2, 3])
def test_point_cloud_of_a_sharp_fold(tmp_path, capsys, seed):
    """The sharp-fold accordion of tests/scan/test_crease.py (N=5 w=12 l=30, flanks 66 deg
    below the ridge: a fold of 132 deg) as a point cloud.  Refused on both seeds while the
    normals were oriented by open3d's propagation ("no trustworthy central crease: the
    ridges found are not folds (largest median bend -35.9 / -34.9 deg)": half the sheet's
    normals flipped across the fold); with the chord rule (scan.io.orient_normals) R within
    2% and every crease point within 0.3 mm (measured: -0.01 / +0.06%, 0.24 / 0.22 mm)."""
    from scan.synthetic import accordion_scan

    A = accordion_scan(R=70.0, N=5, w=12.0, l=30.0, spacing=0.5, noise=0.05, flank_deg=66.0, pleat=0.15,
                       rng=np.random.default_rng(seed))
    p = tmp_path / "sharp_cloud.ply"
    trimesh.PointCloud(A.vertices).export(p)
    code, stdout, err = _run([str(p), "--json", "--N", "5", "--w-mm", "12", "--l-mm", "30"], capsys)
    assert code == 0, err
    d = json.loads(stdout)
    assert abs(d["R_mm"] / A.R - 1) < 0.02
    assert cKDTree(A.crease).query(np.array(d["crease_points"]))[0].max() < 0.3


def _accordion_polyline(N, w, turn_deg, end_turn_deg, per_face=30):
    """Central crease of N + 1 straight faces of length w (mm) in a plane, turning by
    turn_deg at the inner junctions and by end_turn_deg at the first and last, as a
    sheet whose free end faces bend more; returns (dense points, junction arc lengths)."""
    turns = np.radians([end_turn_deg] + [turn_deg] * (N - 2) + [end_turn_deg])
    heading = np.concatenate([[0.0], np.cumsum(turns)])
    corners = np.vstack([[0.0, 0.0], np.cumsum(w * np.c_[np.cos(heading), np.sin(heading)], axis=0)])
    t = np.linspace(0.0, 1.0, per_face, endpoint=False)
    pts = np.vstack([a + t[:, None] * (b - a) for a, b in zip(corners[:-1], corners[1:], strict=True)] + [corners[-1:]])
    return np.c_[pts, np.zeros(len(pts))], w * np.arange(1, N + 1)


@pytest.mark.parametrize("end_turn", [9.0, 12.0])
def test_coverage_refuses_a_crease_missing_an_end_face(end_turn, monkeypatch):
    """A crease traced from the first junction to 2 mm past the last (81% of (N+1) w, as
    analyze-scan traced a scan of the simulated N = 9, l = 100 mm state): the inner faces
    turn evenly (3 deg), so trimming the trace's ends does not move its R and the
    trimming estimate alone kept an R that is 9.7% / 14.5% off the whole crease's (end
    faces turning by 9 / 12 deg); the end-face rule refuses it.  55% of each end face
    traced: past the end-face rule, and the trim estimate then sees the end faces bend
    (R 5.4% / 7.9% off: refused by it)."""
    from types import SimpleNamespace

    from accordion.measure import measure_crease
    from scan import cli

    N, w = 9, 14.3
    L = (N + 1) * w
    pts, sj = _accordion_polyline(N, w, 3.0, end_turn)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    R_true = measure_crease(pts, N=None, w=None).R
    part = pts[(s >= sj[0]) & (s <= sj[-1] + 2.0)]
    R_part = measure_crease(part, N=None, w=None).R
    assert abs(R_part / R_true - 1) > 0.04  # the partial crease's R is wrong ...
    monkeypatch.setattr(cli, "MIN_END_FACE_TRACED", 0.0)
    note = cli._check_coverage(SimpleNamespace(points=part), L, w, sj - sj[0], R_part, None, None)
    assert note is not None and "covers 81%" in note  # ... and the trim estimate alone kept it
    monkeypatch.undo()
    with pytest.raises(cli.AnalysisError, match="0.0 mm past the first junction"):
        cli._check_coverage(SimpleNamespace(points=part), L, w, sj - sj[0], R_part, None, None)
    half = pts[(s >= 0.45 * w) & (s <= L - 0.45 * w)]  # 55% of each end face traced
    R_half = measure_crease(half, N=None, w=None).R
    assert abs(R_half / R_true - 1) > 0.04
    with pytest.raises(cli.AnalysisError, match="R moves by"):  # the trim estimate, not the end-face rule
        cli._check_coverage(SimpleNamespace(points=half), L, w, sj - 0.45 * w, R_half, None, None)


def test_refusal_suggests_a_support_of_half_a_face_when_the_support_is_most_of_one():
    """Simulated N=11 l=56 w=8 scans at filter scale 10 (support 6.4 mm) were refused with
    no ridge; at filter scale 5-7 all five were analysed (R within 2%).  The refusal names
    the filter scale for a support of w/2; no hint when the support is small or w unknown."""
    from argparse import Namespace

    from scan.cli import _support_hint

    args = Namespace(w_mm=8.0, support_mm=None, filter_scale=10.0)
    hint = _support_hint(6.43, args)
    assert "--filter-scale 6.2" in hint
    assert _support_hint(4.5, args) == ""
    assert _support_hint(6.43, Namespace(w_mm=None, support_mm=None, filter_scale=10.0)) == ""
    assert "--support-mm 4" in _support_hint(6.0, Namespace(w_mm=8.0, support_mm=6.0, filter_scale=10.0))


def test_a_scan_in_metres_and_a_support_larger_than_the_surface_are_named(tmp_path, capsys):
    """Outside check (2026-12-13): a sphere exported in metres was analysed without a word
    (H = 50 '1/mm'), and a filter scale far beyond the surface gave no warning; a closed
    sphere at filter scale 1 (the fit fails everywhere) was told to use a *smaller* scale."""
    S = sphere(R=40.0, n=5000)
    p = tmp_path / "m.ply"
    trimesh.Trimesh(S.vertices / 1000.0, S.faces, process=False).export(p)
    code, stdout, err = _run([str(p), "--json", "--curvature-only"], capsys)
    assert code == 0, err
    assert any("in mm?" in w and "metres would be" in w for w in json.loads(stdout)["warnings"])
    p = tmp_path / "s.ply"
    trimesh.Trimesh(S.vertices, S.faces, process=False).export(p)
    code, stdout, err = _run([str(p), "--json", "--curvature-only", "--support-mm", "200"], capsys)
    d = json.loads(stdout)
    assert code == 0 and d["curvature"]["n_trusted"] == 0
    assert any("more than half the surface" in w for w in d["warnings"])
    code, stdout, err = _run([str(p), "--json", "--curvature-only", "--filter-scale", "1"], capsys)
    d = json.loads(stdout)
    said = [d["error"]] if code == 3 else d["warnings"]  # exit 3 where the fit failed at every vertex
    assert any("try a larger --filter-scale" in w for w in said)
    assert not any("smaller --filter-scale" in w for w in said)
    code, stdout, err = _run([str(p), "--json", "--curvature-only"], capsys)
    assert json.loads(stdout)["warnings"] == []


def test_a_closed_surface_wound_inward_is_named(tmp_path, capsys):
    """Outside check (2026-12-13): a sphere with its faces wound inward read H = -1/R without a
    word (H follows the winding, as in MeshLab).  Now a warning says so; the outward sphere and
    an open (hemisphere) patch wound either way get none."""
    from scan.io import wound_inward

    S = sphere(R=40.0, n=5000)
    F_in = S.faces[:, ::-1]
    assert not wound_inward(S.vertices, S.faces) and wound_inward(S.vertices, F_in)
    # pose-invariant: the volume is taken about the centroid
    assert wound_inward(S.vertices + 1000.0, F_in) and not wound_inward(S.vertices - 500.0, S.faces)
    cap = S.faces[(S.vertices[S.faces][:, :, 2] > 0).all(axis=1)]
    assert not wound_inward(S.vertices, cap) and not wound_inward(S.vertices, cap[:, ::-1])
    for faces, inward in ((S.faces, False), (F_in, True)):
        p = tmp_path / "s.ply"
        trimesh.Trimesh(S.vertices, faces, process=False).export(p)
        code, stdout, err = _run([str(p), "--json", "--curvature-only"], capsys)
        d = json.loads(stdout)
        assert code == 0, err
        said = any("wound inward" in w for w in d["warnings"])
        assert said == inward
        assert math.copysign(1.0, d["curvature"]["median_H_per_mm"]) == (-1.0 if inward else 1.0)


@pytest.mark.parametrize("junction", [1, 5])
@pytest.mark.parametrize("cloud", [False, True])
def test_a_crease_ending_inside_the_sheet_is_not_the_central_one(junction, cloud):
    """The central crease runs from one end of the sheet to the other; a transverse crease
    traced from the free edge ends where it meets the central one, w or more inside the
    sheet (a scan of the simulated N=5 l=70 w=10 state printed R = 4.1x the truth from a
    half transverse crease before this test, 2026-12-14).  On a mesh the edge is its
    boundary loops at least a quarter of (N+1) w across; on a point cloud the points whose
    neighbours lie to one side (noise 0.1 mm here, a quarter of the spacing)."""
    from scan.cli import MAX_END_TO_EDGE, _end_distances, _end_problem, _sheet_edge
    from scan.synthetic import accordion_scan

    N, w, l, spacing = 9, 10.0, 30.0, 0.4
    A = accordion_scan(R=60.0, N=N, w=w, l=l, spacing=spacing, noise=0.1 if cloud else 0.0, n_holes=0,
                       outlier_fraction=0.0, pose=False)
    reach = 1.5 * MAX_END_TO_EDGE * w
    edge_for = _sheet_edge(A.vertices, None if cloud else A.faces, reach, 0.25 * (N + 1) * w)
    # the true crease's ends are grid points of the edge (the cloud's: its edge points
    # within two spacings, under the noise)
    edge = edge_for(A.crease)
    ends = _end_distances(A.crease, edge)
    assert max(ends) < (2.0 if cloud else 1e-9 + 1.0) * spacing
    assert _end_problem(ends, w, edge.bound) is None
    # a transverse crease, from the free edge (u = l) to the central crease (u = 0): the
    # generator's grid is s-major, nu points across
    nu = 2 * int(round(l / spacing)) + 1
    i_s = int(round(junction * w / spacing))
    half = A.vertices[i_s * nu + np.arange(nu - 1, nu // 2 - 1, -1)]
    edge = edge_for(half)
    ends = _end_distances(half, edge)
    assert ends[0] < 2.0 * spacing
    if cloud:  # nothing on the edge within reach of the inner end: reach, a lower bound
        assert ends[1] == reach == edge.bound
    else:  # no nearer than the geodesic distance to the sheet's end or its free edges allows
        assert 0.9 * min(w, l) <= ends[1] <= min(junction * w, l) + 1e-9
    assert ends[1] > MAX_END_TO_EDGE * w
    problem = _end_problem(ends, w, edge.bound)
    assert problem and "transverse crease" in problem and "check --w-mm" in problem
    assert ("ends at least" in problem) == cloud
    assert _end_distances(half, None) is None and _end_problem(None, w) is None


def test_the_sheet_edge_is_the_crease_s_own_and_large():
    """A table scanned with the sheet (a separate, larger piece) does not hide the sheet's own
    edge (before, its loop was taken as the only edge and a correct crease was refused, a
    reviewer's reproduction, 2026-12-14); a closed surface, or one whose only opening is a
    small hole, has no edge to test against."""
    from scan.cli import _end_distances, _sheet_edge
    from scan.surfaces import grid_faces
    from scan.synthetic import accordion_scan

    N, w = 9, 10.0
    A = accordion_scan(R=80.0, N=N, w=w, l=30.0, noise=0.0, n_holes=0, outlier_fraction=0.0, pose=False)
    x = np.linspace(-120, 120, 301)
    X, Y = np.meshgrid(x, x, indexing="ij")
    table = np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, A.vertices[:, 2].min() - 15.0)])
    V = np.vstack([A.vertices, table])
    F = np.vstack([A.faces, grid_faces(301, 301) + len(A.vertices)])
    edge = _sheet_edge(V, F, 7.5, 0.25 * (N + 1) * w)(A.crease)
    assert max(_end_distances(A.crease, edge)) < 1e-6
    S = sphere(10.0, 2000)
    assert _sheet_edge(S.vertices, S.faces, 7.5, 1.0)(S.vertices[:5]) is None
    holed = S.faces[~np.all(S.vertices[S.faces][:, :, 2] > 9.9, axis=1)]  # a cap < 3 mm across removed
    assert len(holed) < len(S.faces)
    assert _sheet_edge(S.vertices, holed, 7.5, 25.0)(S.vertices[:5]) is None


def test_cloud_edge_finds_the_edge_and_the_holes():
    """scan.trust.cloud_edge on an idealised accordion cloud with holes and 0.1 mm noise:
    every point of the sheet's outer edge loop, or nearly, is found, and no point three
    spacings or more from any edge."""
    from scipy.spatial import cKDTree

    from scan.synthetic import accordion_scan
    from scan.trust import boundary_mask, cloud_edge

    A = accordion_scan(R=60.0, N=9, w=10.0, l=30.0, spacing=0.4, noise=0.1, outlier_fraction=0.0,
                       rng=np.random.default_rng(3))
    P = A.vertices
    tree = cKDTree(P)
    found = cloud_edge(P, tree, np.arange(len(P)))
    outer = boundary_mask(P, A.faces, math.inf)
    rims = boundary_mask(P, A.faces, 0.0)
    far = cKDTree(P[rims]).query(P)[0] > 3 * 0.4
    assert found[outer].mean() > 0.97
    assert not found[far].any()
    assert cloud_edge(P, tree, np.zeros(0, np.int64)).shape == (0,)
