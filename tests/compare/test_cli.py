"""compare-accordion end to end on a photo rendered from a real (coarse) simulation."""

import json
import math
import re
from pathlib import Path

import cv2
import pytest

from accordion.pattern import Pattern
from compare.cli import main
from compare.simulation import run_simulation
from photo.synthetic import Scene, SideCamera, render_side_photo, side_pose


@pytest.fixture(scope="module")
def sim_and_photo(tmp_path_factory):
    d = tmp_path_factory.mktemp("cmp")
    pat = Pattern.from_mm_deg(7, 80.0, 14.3)
    sim = run_simulation(pat, "coarse")
    assert sim is not None
    Rm, t = side_pose(sim.vertices, sim.crease)
    V = sim.vertices @ Rm.T + t
    C = sim.crease @ Rm.T + t
    lo, hi = V[:, :2].min(axis=0), V[:, :2].max(axis=0)
    ppm = 0.6 * 1200 / (hi - lo).max()
    cam = SideCamera(width=1200, height=900, px_per_mm=ppm, distance_mm=1e5,
                     center_mm=tuple((lo + hi) / 2))
    from accordion.measure import measure_crease
    from accordion.polyline import densify

    m = measure_crease(C, N=7, w=14.3)
    img, truth = render_side_photo(V, sim.faces, densify(C, 20), m.to_input_frame(m.vertices_2d), cam, Scene(seed=1))
    p = d / "sim_photo.png"
    cv2.imwrite(str(p), img)
    from sim.export import ply_bytes

    simjson = d / "result.json"
    simjson.write_text(json.dumps(sim.summary, default=float))
    (d / "state.ply").write_bytes(ply_bytes(sim.vertices, sim.faces, sim.mean_curvature))
    return d, p, simjson, sim, truth, ppm


def test_photo_vs_its_own_simulation(sim_and_photo, capsys):
    d, p, simjson, sim, truth, ppm = sim_and_photo
    out = d / "report"
    code = main([str(p), "--N", "7", "--l-mm", "80", "--w-mm", "14.3", "--px-per-mm", str(ppm),
                 "--sim", str(simjson), "--out", str(out), "--json"])
    o, e = capsys.readouterr()
    assert code == 0, e
    r = json.loads(o)
    for k in ("R_exp_mm", "R_sim_mm", "R_ratio", "regime_exp", "regime_sim", "psi0_eff_deg", "alignment_rms_mm"):
        assert k in r
    # the photo is of the simulated state itself: same R, the crease aligns to a fraction of a mm
    assert r["R_ratio"] == pytest.approx(1.0, abs=0.01)
    assert r["crease_alignment"]["rms_mm"] < 0.1
    html = (out / "report.html").read_text()
    imgs = re.findall(r'<img alt="[^"]*" src="data:image/png;base64,([A-Za-z0-9+/=]+)"', html)
    assert len(imgs) >= 3 and all(len(b) > 1000 for b in imgs)
    # every number in the report's table is the JSON's
    for key, val in re.findall(r"<td><code>([a-zA-Z0-9_]+)</code></td><td>([^<]*)</td>", html):
        v = r[key] if key in r else r["pattern"][key]
        if isinstance(v, float) and math.isfinite(v):
            assert float(val) == pytest.approx(v, rel=1e-5)


def test_pattern_from_metadata_file_and_errors(sim_and_photo, capsys, tmp_path):
    d, p, simjson, sim, truth, ppm = sim_and_photo
    (d / "sim_photo.pattern.json").write_text(json.dumps({"N": 7, "l_mm": 80, "w_mm": 14.3, "image": "../../etc"}))
    code = main([str(p), "--px-per-mm", str(ppm), "--sim", str(simjson), "--json"])
    o, e = capsys.readouterr()
    assert code == 0, e
    (d / "sim_photo.pattern.json").unlink()
    assert main([str(p)]) == 2  # no pattern at all
    capsys.readouterr()
    # outside check (2026-12-13): the pattern was asked for although the --sim result holds it
    assert main([str(p), "--px-per-mm", str(ppm), "--sim", str(simjson), "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert (r["pattern"]["N"], r["pattern"]["l_mm"], r["pattern"]["w_mm"]) == (7, 80.0, 14.3)
    # ... and a coarse simulation was compared without a word
    assert r["simulation_resolution"] == "coarse"
    assert any("coarse bar-and-hinge model" in w for w in r["warnings"])
    assert main([str(tmp_path / "missing.png"), "--N", "5", "--l-mm", "20", "--w-mm", "14"]) == 2
    bad = tmp_path / "bad.json"
    bad.write_text("{}")
    assert main([str(bad), "--N", "5", "--l-mm", "20", "--w-mm", "14"]) == 2
    capsys.readouterr()


def test_batch_table_fig2_and_path_escape(sim_and_photo, capsys, tmp_path):
    import csv
    import shutil

    d, p, simjson, sim, truth, ppm = sim_and_photo
    shutil.copy(p, tmp_path / "a.png")
    (tmp_path / "exps.csv").write_text("file,N,l_mm,w_mm,t_mm\na.png,7,80,14.3,0.1\n")
    out = tmp_path / "out"
    code = main([str(tmp_path / "exps.csv"), "--batch", "--out", str(out), "--json"])
    o, e = capsys.readouterr()
    assert code == 0, e
    with open(out / "batch.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert rows[0]["status"] == "ok"
    # the photo (scale from the pattern length) of the simulated state: same R within 1%
    assert float(rows[0]["R_ratio"]) == pytest.approx(1.0, abs=0.01)
    assert (out / "fig2.png").stat().st_size > 5000 and (out / "phase_diagram.png").is_file()
    assert "data:image/png;base64," in (out / "report.html").read_text()
    (tmp_path / "bad.csv").write_text("file,N,l_mm,w_mm\n../a.png,7,80,14.3\n")
    assert main([str(tmp_path / "bad.csv"), "--batch"]) == 2
    (tmp_path / "bad2.csv").write_text("file,N,l_mm,w_mm\n/etc/passwd,7,80,14.3\n")
    assert main([str(tmp_path / "bad2.csv"), "--batch"]) == 2
    capsys.readouterr()


def test_scan_json_with_mesh_alignment_and_deviation_map(tmp_path, capsys):
    """A point 'scan' of the sample simulation in a random pose (0.02 mm noise), with an
    analyze-scan-like JSON: ICP aligns the simulation to it within the noise."""
    import numpy as np
    import trimesh

    from accordion.measure import measure_crease
    from accordion.synthetic import rotation_matrix
    from compare.simulation import load_simulation

    root = Path(__file__).resolve().parents[2] / "sample_data" / "sim_N7_l80"
    summary = json.loads((root / "result.json").read_text())
    sim = load_simulation(root / "result.json", summary)
    pts, _ = trimesh.sample.sample_surface(trimesh.Trimesh(sim.vertices, sim.faces, process=False), 30000, seed=1)
    rng = np.random.default_rng(2)
    R = rotation_matrix(rng.normal(size=3), 0.9)
    t = np.array([5.0, 40.0, -12.0])
    scan_pts = (pts + 0.02 * rng.standard_normal(pts.shape)) @ R.T + t
    mesh = tmp_path / "scan.ply"
    trimesh.PointCloud(scan_pts).export(mesh)
    crease = sim.crease @ R.T + t
    m = measure_crease(crease, N=7, w=14.3)
    exp = {"n_vertices": len(scan_pts), "crease_points": crease.tolist(), "regime": None, **m.to_dict("mm")}
    ej = tmp_path / "scan.json"
    ej.write_text(json.dumps(exp, default=float))
    out = tmp_path / "rep"
    code = main([str(ej), "--N", "7", "--l-mm", "80", "--w-mm", "14.3", "--sim", str(root / "result.json"),
                 "--scan-mesh", str(mesh), "--out", str(out), "--json"])
    o, e = capsys.readouterr()
    assert code == 0, e
    r = json.loads(o)
    assert r["alignment_rms_mm"] < 0.05
    assert (out / "deviation.png").stat().st_size > 5000


def _photo_json(sim_and_photo, capsys):
    from photo.cli import main as photo_main

    d, p, simjson, sim, truth, ppm = sim_and_photo
    assert photo_main([str(p), "--N", "7", "--w-mm", "14.3", "--px-per-mm", str(ppm), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("edit, what", [
    ({"R_mm": "abc"}, "R_mm"), ({"R_mm": -62.5}, "positive"), ({"R_mm": float("nan")}, "R_mm"),
    ({"R_mm_ci95": [1.0]}, "R_mm_ci95"), ({"crease_px": [[1, 2]]}, "crease_px"), ({"crease_px": "x"}, "crease_px"),
    ({"px_per_mm": None}, "px_per_mm"), ({"px_per_mm": 0}, "px_per_mm"),
])
def test_a_malformed_experiment_json_exits_2(sim_and_photo, capsys, tmp_path, edit, what):
    """Outside check (2026-12-13): these went through (R_mm NaN or negative: exit 0) or
    crashed as 'internal error' (exit 3)."""
    d, p, simjson, *_ = sim_and_photo
    r = {**_photo_json(sim_and_photo, capsys), **edit}
    f = tmp_path / "exp.json"
    f.write_text(json.dumps(r))
    assert main([str(f), "--sim", str(simjson), "--N", "7", "--l-mm", "80", "--w-mm", "14.3", "--json"]) == 2
    o, e = capsys.readouterr()
    assert what in json.loads(o)["error"] and e.strip().splitlines()[-1].startswith("error:")


def test_a_simulation_of_another_pattern_is_refused_and_a_vertex_mismatch_named(sim_and_photo, capsys, tmp_path):
    """Outside check (2026-12-13): the N=7 l=80 simulation was compared under flags N=13
    l=61.34 Psi0=120 with exit 0, the report naming the flags' pattern."""
    d, p, simjson, *_ = sim_and_photo
    f = tmp_path / "exp.json"
    f.write_text(json.dumps(_photo_json(sim_and_photo, capsys)))
    base = [str(f), "--sim", str(simjson), "--json"]
    assert main(base + ["--N", "13", "--l-mm", "80", "--w-mm", "14.3"]) == 2
    assert "N = 7" in json.loads(capsys.readouterr().out)["error"]
    assert main(base + ["--N", "7", "--l-mm", "61.34", "--w-mm", "14.3"]) == 2
    capsys.readouterr()
    assert main(base + ["--N", "7", "--l-mm", "80", "--w-mm", "14.3", "--psi0-deg", "120"]) == 2
    assert "Psi0" in json.loads(capsys.readouterr().out)["error"]
    assert main(base + ["--N", "7", "--l-mm", "80", "--w-mm", "14.3"]) == 0  # the simulation's own Psi0
    r = json.loads(capsys.readouterr().out)
    assert r["pattern"]["psi0_deg"] == pytest.approx(90.0)
    assert [w for w in r["warnings"] if "coarse bar-and-hinge" not in w] == []  # the sim here is coarse
    exp = json.loads(f.read_text())
    exp["vertices_px"] = exp["vertices_px"][:5]
    f.write_text(json.dumps(exp))
    assert main(base + ["--N", "7", "--l-mm", "80", "--w-mm", "14.3"]) == 0
    assert any("5 vertices" in w for w in json.loads(capsys.readouterr().out)["warnings"])


def test_out_refuses_before_writing_a_report(sim_and_photo, capsys, tmp_path):
    """Outside check (2026-12-13): with --out the folder of the --sim result.json the
    refusal came after report.html and three pictures had been written beside it."""
    import shutil

    d, p, simjson, sim, truth, ppm = sim_and_photo
    folder = tmp_path / "simcopy"
    folder.mkdir()
    shutil.copy(simjson, folder / "result.json")
    before = sorted(x.name for x in folder.iterdir())
    code = main([str(p), "--N", "7", "--l-mm", "80", "--w-mm", "14.3", "--px-per-mm", str(ppm),
                 "--sim", str(folder / "result.json"), "--out", str(folder), "--json"])
    assert code == 2 and "overwrite the input" in json.loads(capsys.readouterr().out)["error"]
    assert sorted(x.name for x in folder.iterdir() if x.name != ".creaselab-manifest.json") == before
