"""simulate-accordion through its command line (shared/CONVENTIONS.md)."""

import json

import numpy as np
import pytest

from sim.cli import main

SMALL = ["--N", "3", "--l-mm", "20", "--w-mm", "14.3", "--resolution", "coarse"]
KEYS = ["params", "R_mm", "regime", "crease_points", "psi_edge_dev2_deg2", "converged", "n_dofs",
        "newton_iterations", "energy", "elapsed_s", "curvature_per_mm", "R_mm_ci95", "kappa_discrete_per_mm"]


@pytest.fixture(scope="module")
def run_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim")
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(SMALL + ["--json", "--out", str(out)])
    return code, json.loads(buf.getvalue()), out


def test_json_contract(run_out):
    code, d, _ = run_out
    assert code == 0
    for k in KEYS:
        assert k in d, k
    assert d["converged"] is True
    assert d["R_mm"] > 0 and np.isfinite(d["R_mm"])
    assert d["params"]["l_mm"] == 20 and d["params"]["psi0_deg"] == 90
    pts = np.asarray(d["crease_points"])
    assert pts.shape[1] == 3 and len(pts) == 5  # coarse: the N + 2 crease nodes
    assert set(d["energy"]) >= {"membrane", "bending", "crease_central", "crease_transverse", "total"}
    assert d["energy"]["total"] == pytest.approx(sum(v for k, v in d["energy"].items() if k != "total"))


def test_coarse_mesh_decides_no_regime(run_out):
    """The coarse N5B8-like mesh cannot facet and its unfolded creases move the free edges:
    measured N=13, l=60 coarse was classified III before this rule.  The evidence stays."""
    _, d, _ = run_out
    assert d["regime"] is None
    ev = d["regime_evidence"]
    assert "coarse" in ev["basis"] and len(ev["edge_out_of_plane"]) == 2


def test_output_files(run_out):
    _, d, out = run_out
    for name in ("state.ply", "result.json", "shape.png", "state.vtu", "state.fold", "pattern.svg"):
        assert (out / name).is_file(), name
    ply = (out / "state.ply").read_text().splitlines()
    assert "property float mean_curvature" in ply
    nv = int(next(line for line in ply if line.startswith("element vertex")).split()[-1])
    assert nv == 5 * 3 + 8  # whole coarse sheet: 5 x 3 grid corners + 8 face centres (half model mirrored)
    assert json.loads((out / "result.json").read_text())["R_mm"] == pytest.approx(d["R_mm"])


def test_fold_export_signs(run_out):
    """FOLD: foldAngle in degrees, valley positive, mountain negative; the central crease is a
    mountain (accordion.pattern) and folds to pi - Psi0 = 90 deg."""
    _, _, out = run_out
    fold = json.loads((out / "state.fold").read_text())
    X = np.asarray(fold["vertices_coords"])
    E = np.asarray(fold["edges_vertices"])
    ang = np.asarray(fold["edges_foldAngle"])
    asg = np.asarray(fold["edges_assignment"])
    central = (np.abs(X[E[:, 0], 0]) < 1e-9) & (np.abs(X[E[:, 1], 0]) < 1e-9)
    assert np.all(asg[central] == "M")
    assert np.all(ang[central] < 0)
    assert np.all(ang[asg == "V"] > 0)
    assert np.median(np.abs(ang[central])) == pytest.approx(90, abs=15)


@pytest.mark.parametrize("argv", [["--N", "0", "--l-mm", "20", "--w-mm", "10"],
                                  ["--N", "3", "--l-mm", "20", "--w-mm", "10", "--psi0-deg", "200"],
                                  ["--N", "4", "--l-mm", "20", "--w-mm", "10", "--model", "half"],
                                  ["--l-mm", "20", "--w-mm", "10"]])
def test_bad_input_exits_2(argv, capsys):
    assert main(argv + ["--json"]) == 2
    err = capsys.readouterr()
    assert err.err.strip().splitlines()[-1].startswith("error:")
    assert json.loads(err.out)["exit_code"] == 2


def test_not_converged_exits_3_with_residual(capsys):
    assert main(SMALL + ["--max-iter", "2", "--json"]) == 3
    cap = capsys.readouterr()
    line = cap.err.strip().splitlines()[-1]
    assert line.startswith("error:") and "residual" in line
    assert json.loads(cap.out)["exit_code"] == 3


def test_timeout_exits_3_within_bound(capsys):
    import time

    t0 = time.perf_counter()
    argv = ["--N", "3", "--l-mm", "20", "--w-mm", "14.3", "--resolution", "medium", "--timeout", "0.5"]
    assert main(argv) == 3
    assert time.perf_counter() - t0 < 10
    assert "timeout" in capsys.readouterr().err


def test_thermal_creases_flag(capsys):
    """--thermal-creases: the paper's crease strain is recorded and stored as its own energy;
    without it the creases keep their length (crease_strain 0, no such energy)."""
    code = main(SMALL + ["--json", "--quiet", "--thermal-creases"])
    d = json.loads(capsys.readouterr().out)
    assert code == 0 and d["converged"] is True
    assert d["params"]["crease_strain"] == pytest.approx(0.0935, abs=1e-4)
    assert d["energy"]["crease_stretch"] > 0
    assert d["energy"]["total"] == pytest.approx(sum(v for k, v in d["energy"].items() if k != "total"))


def test_default_creases_keep_their_length(run_out):
    _, d, _ = run_out
    assert d["params"]["crease_strain"] == 0.0 and "crease_stretch" not in d["energy"]


def test_auto_resolution_warns_when_R_is_not_converged(capsys, monkeypatch):
    """--resolution auto that ends without two meshes agreeing to 1% said so only in
    resolution_reason, with warnings empty (outside check, 2026-12-13: N=5 l=10 w=10, the
    last refinement moved R by 25%).  Two cheap levels here (h = w and h = w/1.5 disagree
    by far more than 1%); with a tolerance that they meet, no warning."""
    import sim.cli as cli

    monkeypatch.setattr(cli, "AUTO_LEVELS", (("h=w", None, 1.0), ("h=w/1.5", None, 1 / 1.5)))
    argv = ["--N", "3", "--l-mm", "12", "--w-mm", "10", "--json", "--quiet"]
    assert main(argv) == 0
    d = json.loads(capsys.readouterr().out)
    assert "not converged" in d["resolution_reason"]
    warned = [w for w in d["warnings"] if "not converged under mesh refinement" in w]
    assert len(warned) == 1 and "h=w -> h=w/1.5" in warned[0]
    monkeypatch.setattr(cli, "AUTO_RTOL", 10.0)
    assert main(argv) == 0
    d = json.loads(capsys.readouterr().out)
    assert "is converged" in d["resolution_reason"]
    assert not any("not converged" in w for w in d["warnings"])
