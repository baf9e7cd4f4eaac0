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
                                  ["--N", "100000", "--l-mm", "10", "--w-mm", "10"],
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


def test_auto_with_holes_refines_the_creases(capsys, monkeypatch):
    """--holes --resolution auto went through the h = w/1.5 ... fine levels, which with holes
    keep the creases' elements at r/3 and only change the faces' (0.4% in R): it called R
    converged without refining where R moves (N=3 l=12 w=10 t=0.3: 63.6 mm at r/3 against 65.7
    converged).  With holes the levels now halve h_min at fixed h_max; two cheap ones here."""
    import re

    import sim.cli as cli

    monkeypatch.setattr(cli, "AUTO_HOLE_LEVELS", (1.0, 2.0))
    monkeypatch.setattr(cli, "AUTO_FACE_MAX_DOFS", 0)  # the faces' levels: the tests below
    argv = ["--N", "3", "--l-mm", "12", "--w-mm", "10", "--t-mm", "0.3", "--holes", "--json", "--quiet"]
    assert main(argv) == 0
    d = json.loads(capsys.readouterr().out)
    r_hole = 2**0.5 * 0.9
    assert "h_min=r/1:" in d["resolution_reason"] and "h_min=r/2:" in d["resolution_reason"]
    dofs = [int(n) for n in re.findall(r"h_min=r/\d: R = [\d.]+ mm \((\d+) DOFs", d["resolution_reason"])]
    assert len(dofs) == 2 and dofs[1] > dofs[0]
    # the first level starts from medium without holes, the second from the first's
    # equilibrium (mesh sequencing)
    assert re.search(r"start: medium without holes, R = [\d.]+ mm \(\d+ DOFs\)", d["resolution_reason"])
    assert re.search(r"h_min=r/1: R = [\d.]+ mm \(\d+ DOFs, from medium without holes\)", d["resolution_reason"])
    assert re.search(r"h_min=r/2: R = [\d.]+ mm \(\d+ DOFs, from the level before\)", d["resolution_reason"])
    assert d["mesh_sequencing"] is not None and d["mesh_sequencing"]["fallback"] is False
    assert d["params"]["h_mm"] == pytest.approx(10 / 3)
    assert d["params"]["h_min_mm"] <= 1.3 * r_hole / (1.0 if d["params"]["resolution"] == "h_min=r/1" else 2.0)


def _levels(reason):
    """(label, R mm, DOFs) of each level in a resolution_reason."""
    import re

    return [(m[0], float(m[1]), int(m[2]))
            for m in re.findall(r"(h_min=r/[\d.]+(?:, h_max=w/[\d.]+)?): R = ([\d.]+) mm \((\d+) DOFs", reason)]


def test_auto_with_holes_refines_the_faces(capsys):
    """--holes --resolution auto refined only the creases' elements (h_min) at the faces' w/3
    and called R converged (N=3 l=12 w=10 t=0.3: r/6 and r/12 agree to 0.7%), while refining
    the faces moves R by 11% (2026-12-14, benchmarks/results/sim_convergence_faces_t0.3.csv):
    the faces' elastic ridges are a few mm wide.  The whole default chain here (~30 s): after
    the creases' levels the faces' largest element goes w/3 -> w/12 -> w/24 -> w/36, each level
    from the one before; where two agree to 1% the creases are refined once more at the coarser
    one's faces, and that level is reported as converged only if it agrees too (measured: r/12
    at w/24 moves R by 2.8%, so the finest is reported with the warning)."""
    argv = ["--N", "3", "--l-mm", "12", "--w-mm", "10", "--t-mm", "0.3", "--holes", "--json", "--quiet"]
    assert main(argv) == 0
    d = json.loads(capsys.readouterr().out)
    levels = _levels(d["resolution_reason"])
    R = dict((label, r) for label, r, _ in levels)
    creases = R["h_min=r/6"]
    assert abs(R["h_min=r/12"] - creases) <= 0.01 * creases  # the creases' check passes at w/3
    faces = [R[f"h_min=r/6, h_max=w/{div}"] for div in (12, 24, 36)]
    assert abs(faces[0] - creases) > 0.03 * creases and creases - faces[1] > 0.08 * creases  # where R moved
    assert abs(faces[2] - faces[1]) <= 0.01 * faces[1]  # the faces agree at w/24 -> w/36 ...
    cross = R["h_min=r/12, h_max=w/24"]  # ... so the creases are refined again at w/24, last
    assert levels[-1][0] == "h_min=r/12, h_max=w/24" and d["params"]["h_mm"] == pytest.approx(10 / 24)
    if abs(cross - faces[1]) <= 0.01 * faces[1]:
        assert d["params"]["resolution"] == "h_min=r/6, h_max=w/24" and not d["warnings"]
        assert d["R_mm"] == pytest.approx(faces[1], rel=1e-3)  # (the reason prints 4 digits)
    else:
        assert d["params"]["resolution"] == "h_min=r/12, h_max=w/24"
        assert d["R_mm"] == pytest.approx(cross, rel=1e-3)
        assert len(d["warnings"]) == 1 and "refining the creases again at the faces' size" in d["warnings"][0]


def test_auto_with_holes_says_when_the_faces_are_not_refined(capsys, monkeypatch):
    """A face level too large to run (the paper's N=13 l=60 w=14.3 needs 254k DOFs at w/36):
    the creases' converged level is reported, with a warning that the faces were not refined;
    one that runs and moves R by more than 1% is reported with the "not converged" warning."""
    import sim.cli as cli

    monkeypatch.setattr(cli, "AUTO_HOLE_LEVELS", (6.0, 12.0))
    monkeypatch.setattr(cli, "AUTO_FACE_MAX_DOFS", 3000)  # r/6 at w/12: 3951 DOFs (3914 free)
    argv = ["--N", "3", "--l-mm", "12", "--w-mm", "10", "--t-mm", "0.3", "--holes", "--json", "--quiet"]
    assert main(argv) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["params"]["resolution"] == "h_min=r/6" and d["params"]["h_mm"] == pytest.approx(10 / 3)
    assert "the faces were not refined" in d["resolution_reason"] and "would need ~3951 DOFs" in d["resolution_reason"]
    assert len(d["warnings"]) == 1 and "faces' element size was not checked" in d["warnings"][0]
    monkeypatch.setattr(cli, "AUTO_FACE_MAX_DOFS", 40000)
    monkeypatch.setattr(cli, "AUTO_FACE_DIVS", (12.0,))
    assert main(argv) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["params"]["resolution"] == "h_min=r/6, h_max=w/12"
    levels = dict((label, R) for label, R, _ in _levels(d["resolution_reason"]))
    assert d["R_mm"] == pytest.approx(levels["h_min=r/6, h_max=w/12"], rel=1e-3)
    warned = [w for w in d["warnings"] if "not converged under mesh refinement" in w]
    assert len(warned) == 1 and "refining the faces (h_min=r/6 -> h_min=r/6, h_max=w/12)" in warned[0]
    # two face levels that agree (the same one twice) whose creases' check at their faces is
    # too large to run: the face level is reported, with a warning that the creases were not
    # refined again there
    monkeypatch.setattr(cli, "AUTO_FACE_DIVS", (12.0, 12.0))
    monkeypatch.setattr(cli, "AUTO_FACE_MAX_DOFS", 5000)  # r/12 at w/12: 5421 DOFs
    assert main(argv) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["params"]["resolution"] == "h_min=r/6, h_max=w/12" and d["params"]["h_mm"] == pytest.approx(10 / 12)
    assert "the creases were not refined again there" in d["resolution_reason"]
    assert len(d["warnings"]) == 1
    assert "creases' element size at h_min=r/6, h_max=w/12 was not checked" in d["warnings"][0]


@pytest.mark.parametrize("w_mm, t_mm", [("10", "1.5"), ("2.6", "0.3")])
def test_holes_that_do_not_fit_exit_2(capsys, w_mm, t_mm):
    """Holes of radius r that take most of the central crease: t = 1.5 mm, w = 10 mm (2 r > w)
    ran and printed R = 417 mm from 6 points, t = 0.3, w = 2.6 (2 r = 0.98 w) R = 59 mm from 8
    (outside-style checks, 2026-12-13).  Refused from 4 r > w."""
    argv = ["--N", "3", "--l-mm", "12", "--w-mm", w_mm, "--t-mm", t_mm, "--holes", "--resolution", "medium",
            "--json", "--quiet"]
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert "error: the holes at the vertices" in captured.err and "4 r <= w" in captured.err
    assert json.loads(captured.out)["exit_code"] == 2


def _flat_dihedral(fold, frame):
    """Fold angles (deg, valley positive) of every interior edge from a FOLD frame's own
    coordinates (independent of sim.hinge): sign from the side the opposite vertex lies on."""
    x = np.asarray(frame["vertices_coords"], float)
    F = np.asarray(fold["faces_vertices"])
    E = np.asarray(fold["edges_vertices"])
    out = np.full(len(E), np.nan)
    faces_of = {}
    for f, tri in enumerate(F):
        for k in range(3):
            a, b = tri[k], tri[(k + 1) % 3]
            faces_of.setdefault((a, b), f)
    for e, (a, b) in enumerate(E):
        fa, fb = faces_of.get((a, b)), faces_of.get((b, a))
        if fa is None or fb is None:
            continue
        na = np.cross(x[F[fa][1]] - x[F[fa][0]], x[F[fa][2]] - x[F[fa][0]])
        nb = np.cross(x[F[fb][1]] - x[F[fb][0]], x[F[fb][2]] - x[F[fb][0]])
        na, nb = na / np.linalg.norm(na), nb / np.linalg.norm(nb)
        ang = np.degrees(np.arccos(np.clip(na @ nb, -1, 1)))
        opp = [v for v in F[fb] if v not in (a, b)][0]
        out[e] = ang if (x[opp] - x[a]) @ na > 0 else -ang  # valley: the far face rises on na's side
    return out


def test_fold_assignment_follows_the_pattern_not_the_fold(tmp_path, capsys):
    """Outside check (2026-12-13): an edge was M/V only when folded by > 5 deg, so at
    Psi0 = 176 deg the FOLD file had no creases, and face edges bent by up to 121 deg were
    written as flat (0 deg) in the folded frame.  Now every edge on a crease line carries the
    pattern's M/V; the crease-pattern frame holds the rest fold angles (-/+ (180 - Psi0)),
    the folded frame every edge's measured angle."""
    out = tmp_path / "o"
    argv = ["--N", "3", "--l-mm", "10", "--w-mm", "10", "--resolution", "coarse", "--psi0-deg", "176",
            "--out", str(out), "--quiet"]
    assert main(argv) == 0
    capsys.readouterr()
    fold = json.loads((out / "state.fold").read_text())
    X = np.asarray(fold["vertices_coords"])
    E = np.asarray(fold["edges_vertices"])
    asg = np.asarray(fold["edges_assignment"])
    central = (np.abs(X[E, 0]) < 1e-9).all(axis=1)
    transverse = np.zeros(len(E), bool)
    for i in (1, 2, 3):
        transverse |= (np.abs(X[E, 1] - 10.0 * i) < 1e-9).all(axis=1)
    assert np.all(asg[central] == "M") and np.all(np.isin(asg[transverse], ["M", "V"]))
    assert np.all(~np.isin(asg[~(central | transverse)], ["M", "V"]))
    assert central.sum() == 4 and transverse.sum() == 6  # coarse: one edge per face side
    target = np.asarray(fold["edges_foldAngle"])
    assert np.allclose(target[asg == "M"], -4.0) and np.allclose(target[asg == "V"], 4.0)
    assert np.all(target[~np.isin(asg, ["M", "V"])] == 0.0)
    folded = fold["file_frames"][0]
    measured = np.asarray(folded["edges_foldAngle"])
    mine = _flat_dihedral(fold, folded)
    inner = np.isfinite(mine)
    assert np.allclose(measured[inner], mine[inner], atol=1e-4)
    assert np.all(measured[~inner] == 0.0) and np.all(asg[~inner] == "B")
    assert np.abs(measured[asg == "F"]).max() > 0.5  # the faces bend: not written as flat
    assert np.all(np.sign(measured[np.isin(asg, ["M", "V"])]) == np.where(asg[np.isin(asg, ["M", "V"])] == "V", 1, -1))


def test_result_json_has_elapsed_and_foreign_files_are_refused_first(tmp_path, capsys):
    """Outside check (2026-12-13): result.json lacked elapsed_s (only stdout had it), and a
    foreign pattern.svg in --out was refused only after the simulation and five files."""
    out = tmp_path / "o"
    assert main(SMALL + ["--json", "--out", str(out)]) == 0
    d = json.loads(capsys.readouterr().out)
    written = json.loads((out / "result.json").read_text())
    assert written["elapsed_s"] == d["elapsed_s"] > 0
    # which code and libraries made it (accordion.provenance), in the file as on stdout
    assert written["software"] == d["software"] and d["software"]["packages"]["numpy"] == np.__version__
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "pattern.svg").write_text("x")
    assert main(SMALL + ["--json", "--out", str(mine)]) == 2
    assert "pattern.svg" in capsys.readouterr().err
    assert sorted(p.name for p in mine.iterdir()) == ["pattern.svg"]


def test_an_absurd_element_size_is_bad_input(capsys):
    assert main(["--N", "3", "--l-mm", "10", "--w-mm", "10", "--h-mm", "1e-9", "--json"]) == 2
    cap = capsys.readouterr()
    assert "element" in cap.err.strip().splitlines()[-1] and json.loads(cap.out)["exit_code"] == 2


def test_a_flat_sheet_has_no_radius_at_all(capsys):
    """Outside check: at Psi0 = 180 deg R_mm was null but R_vertex_mm 5e11 mm."""
    assert main(["--N", "3", "--l-mm", "10", "--w-mm", "10", "--resolution", "coarse", "--psi0-deg", "180",
                 "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["R_mm"] is None and d["R_vertex_mm"] is None


def test_auto_names_a_timeout_that_ended_the_refinement(monkeypatch, capsys):
    """Outside check (2026-12-13): --resolution auto with --timeout reported the coarser
    level as 'not converged within the meshes tried' without a word of the timeout.  The
    second level here (h = w/40, ~100k DOFs) cannot finish within the timeout."""
    import sim.cli as cli

    monkeypatch.setattr(cli, "AUTO_LEVELS", (("h=w/1.5", None, 1 / 1.5), ("h=w/40", None, 1 / 40)))
    assert main(["--N", "3", "--l-mm", "10", "--w-mm", "10", "--timeout", "8", "--json", "--quiet"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["resolution"] == "h=w/1.5"
    assert "--timeout" in d["resolution_reason"]
    assert any("not checked" in w and "--timeout of 8 s" in w for w in d["warnings"])


def test_cholmod_without_cvxopt_exits_2_before_any_work(capsys, monkeypatch, tmp_path):
    import sys

    monkeypatch.setitem(sys.modules, "cvxopt", None)  # import cvxopt raises ImportError
    monkeypatch.setitem(sys.modules, "cvxopt.cholmod", None)
    out = tmp_path / "run"
    argv = ["--N", "3", "--l-mm", "12", "--w-mm", "10", "--linear-solver", "cholmod", "--out", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "error: --linear-solver cholmod needs cvxopt" in err
    assert not out.exists() or not any(out.iterdir())


def test_the_linear_solver_is_reported(capsys):
    # the one that ran: auto is qdldl below AUTO_PARDISO_MIN_DOFS free DOFs (349 here) and
    # pardiso from there up where pypardiso imports (1061 DOFs), else qdldl
    from sim.newton import AUTO_PARDISO_MIN_DOFS, _pardiso_available

    small = ["--N", "3", "--l-mm", "12", "--w-mm", "10", "--h-mm", "5", "--json", "--quiet"]
    assert main(small) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["n_dofs"] < AUTO_PARDISO_MIN_DOFS and d["params"]["linear_solver"] == "qdldl"
    larger = ["--N", "5", "--l-mm", "20", "--w-mm", "10", "--resolution", "medium", "--model", "half", "--json",
              "--quiet"]
    assert main(larger) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["n_dofs"] >= AUTO_PARDISO_MIN_DOFS
    assert d["params"]["linear_solver"] == ("pardiso" if _pardiso_available() else "qdldl")
    assert main(larger + ["--linear-solver", "qdldl"]) == 0
    assert json.loads(capsys.readouterr().out)["params"]["linear_solver"] == "qdldl"


def test_auto_falls_back_to_qdldl_and_pardiso_without_mkl_exits_2(capsys, monkeypatch, tmp_path):
    import sys

    from sim.newton import resolve_linear_solver

    monkeypatch.setitem(sys.modules, "pypardiso", None)  # import pypardiso raises ImportError
    assert resolve_linear_solver("auto", 10**5) == "qdldl"
    out = tmp_path / "run"
    argv = ["--N", "3", "--l-mm", "12", "--w-mm", "10", "--linear-solver", "pardiso", "--out", str(out)]
    assert main(argv) == 2
    assert "error: --linear-solver pardiso needs pypardiso" in capsys.readouterr().err
    assert not out.exists() or not any(out.iterdir())


def test_a_small_model_does_not_load_pardiso():
    """'auto' below AUTO_PARDISO_MIN_DOFS takes QDLDL without importing pypardiso (whose
    import, finding MKL, cost 0.2-0.5 s of the 1.7-1.9 s coarse run, 2026-12-14); in a fresh
    interpreter, so that no earlier test has imported it."""
    import importlib.util
    import subprocess
    import sys

    if importlib.util.find_spec("pypardiso") is None:
        pytest.skip("pypardiso not installed: nothing to not import")
    code = ("import sys; from sim.newton import resolve_linear_solver as r; "
            "print(r('auto', 213), 'pypardiso' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["qdldl", "False"]


def test_a_wrong_mkl_path_found_for_pypardiso_is_taken_back(tmp_path):
    """_pardiso_available points pypardiso at the mkl_rt it finds in sys.prefix's lib folder;
    a file there that is no library (here an empty one, sys.prefix moved to it) makes the
    import fail, and the variable is removed again instead of staying set for later imports
    and child processes.  One set by the user is left as it is."""
    import os
    import subprocess
    import sys

    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "libmkl_rt.so.9").write_bytes(b"")
    code = ("import os, sys; sys.prefix = sys.argv[1]; import site; site.USER_BASE = sys.argv[1]; "
            "from sim.newton import _pardiso_available as a; "
            "print(a(), os.environ.get('PYPARDISO_MKL_RT'))")
    env = {k: v for k, v in os.environ.items() if k != "PYPARDISO_MKL_RT"}
    out = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True,
                         env=env, check=True).stdout.split()
    assert out[1] == "None"  # (out[0] True only where find_library finds a system MKL)
    env["PYPARDISO_MKL_RT"] = str(tmp_path / "lib" / "libmkl_rt.so.9")
    out = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True,
                         env=env, check=True).stdout.split()
    assert out == ["False", env["PYPARDISO_MKL_RT"]]


def test_medium_with_holes_starts_from_medium_without_holes(capsys):
    """--resolution medium --holes folds medium without holes first and starts the holes
    mesh from it (mesh sequencing): on N=3 l=12 w=10 t=0.3 the equilibrium folded from flat
    (measured 2026-12-13: R = 63.631751 mm both, 15 Newton iterations against 142)."""
    from accordion.pattern import Pattern
    from sim.observables import measure_R
    from sim.simulate import simulate

    argv = ["--N", "3", "--l-mm", "12", "--w-mm", "10", "--t-mm", "0.3", "--holes", "--resolution", "medium",
            "--model", "half", "--json", "--quiet"]
    assert main(argv) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["resolution_reason"] == "requested (from medium without holes)"
    assert d["mesh_sequencing"] is not None and d["mesh_sequencing"]["fallback"] is False
    flat = simulate(Pattern.from_mm_deg(3, 12.0, 10.0, 0.3), "medium", half=True, holes=True, mirror_check=False)
    assert d["R_mm"] == pytest.approx(measure_R(flat)[0].R, rel=1e-5)


def test_a_zigzag_state_reports_no_R_and_no_regime():
    """N=5 l=60 w=10 t=0.3 with holes, h_min = r/4.5, h_max = w/3, folded from flat: the
    central crease zig-zags (measured 2026-12-14: vertices +77, -78, +82, -78, +77 deg; the
    lower-energy state on this mesh and on the r/3 one, where the protocol stops in a curved
    metastable state).  A circle through it gave "R = 104.5 mm" until then; now R, the
    curvature and the regime are null and a warning says why (~20-40 s)."""
    from accordion.pattern import Pattern
    from sim.cli import summarize
    from sim.simulate import simulate

    p = Pattern(N=5, l=60.0, w=10.0, t=0.3)
    res = simulate(p, holes=True, sizes=(p.hole_radius / 4.5, p.w / 3), half=True, mirror_check=False)
    assert res.success
    s = summarize(res, "sizes")
    th = np.asarray(s["turning_angles_deg"])
    assert len(th) == 5 and np.all(np.abs(th) > 30) and np.all(np.sign(th[1:]) == -np.sign(th[:-1]))
    assert s["crease_zigzag"] is True
    assert s["R_mm"] is None and s["curvature_per_mm"] is None and s["R_vertex_mm"] is None
    assert s["regime"] is None and "zig-zags" in s["regime_evidence"]["basis"]
    assert any("zig-zags" in w for w in s["warnings"])
    json.dumps(s)  # JSON-ready


def test_a_stopped_run_resumes_from_its_last_stage(tmp_path, capsys, monkeypatch):
    """With --out, a folding stopped part way keeps its finished stages in the folder
    (sim/checkpoint.py), and the same command resumes from them: the equilibrium of the
    uninterrupted run, to the bit; the checkpoints go once the results are written."""
    import sys

    import sim.simulate  # noqa: F401

    argv = ["--N", "5", "--l-mm", "30", "--w-mm", "14.3", "--psi0-deg", "140", "--h-mm", str(14.3 / 1.5), "--json"]
    ref_dir, out = tmp_path / "ref", tmp_path / "o"
    assert main(argv + ["--out", str(ref_dir)]) == 0
    ref = json.loads(capsys.readouterr().out)
    assert ref["resumed"] is None and not list(ref_dir.glob("checkpoint-*"))
    # a timeout says that the same command resumes
    assert main(argv + ["--out", str(tmp_path / "t"), "--timeout", "0.01"]) == 3
    assert "resumes from the last finished stage" in capsys.readouterr().err
    # stopped (Ctrl-C) in the 6th Newton solve: at least one stage finished, not all
    module = sys.modules["sim.simulate"]
    solve, calls = module._solve_stage, []

    def interrupted(*a, **k):
        calls.append(1)
        if len(calls) == 6:
            raise KeyboardInterrupt
        return solve(*a, **k)

    monkeypatch.setattr(module, "_solve_stage", interrupted)
    assert main(argv + ["--out", str(out)]) == 130
    capsys.readouterr()
    (ck,) = out.glob("checkpoint-*.npz")
    monkeypatch.setattr(module, "_solve_stage", solve)
    assert main(argv + ["--out", str(out)]) == 0
    cap = capsys.readouterr()
    d = json.loads(cap.out)
    assert "resuming from the checkpoint after stage" in cap.err
    assert 1 <= d["resumed"]["stages_done"] < 10
    assert d["R_mm"] == ref["R_mm"] and d["energy"] == ref["energy"] and d["crease_points"] == ref["crease_points"]
    assert d["newton_iterations"] == ref["newton_iterations"] and d["stages"] == ref["stages"]
    assert (out / "state.ply").read_bytes() == (ref_dir / "state.ply").read_bytes()
    assert not ck.exists() and "checkpoint" not in (out / ".creaselab-manifest.json").read_text()


def test_a_foreign_checkpoint_file_is_refused_before_the_work(tmp_path, capsys):
    out = tmp_path / "o"
    out.mkdir()
    (out / "checkpoint-0123.npz").write_bytes(b"mine")
    assert main(SMALL + ["--out", str(out)]) == 2
    assert "checkpoint-0123.npz" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["checkpoint-0123.npz"]


def test_seeds_report_the_lowest_energy_equilibrium_and_every_path(tmp_path, capsys):
    """--seeds K folds K imperfection seeds and reports the converged one of lowest energy,
    every seed's R and energy in 'paths', how many equilibria they reached and R's spread (a
    warning beyond PATH_RTOL).  Which seeds reach which equilibrium depends on rounding, so
    the test checks the record against its own definition, not a list of values."""
    from sim.cli import PATH_RTOL, PATH_SAME_E, PATH_SAME_R

    out = tmp_path / "o"
    argv = ["--N", "3", "--l-mm", "12", "--w-mm", "10", "--h-mm", "5", "--json"]
    assert main(argv + ["--seeds", "3", "--seed", "4", "--out", str(out)]) == 0
    d = json.loads(capsys.readouterr().out)
    paths = d["paths"]
    seeds = paths["seeds"]
    assert [s["seed"] for s in seeds] == [4, 5, 6] and all(s["converged"] for s in seeds)
    best = min(seeds, key=lambda s: s["energy_total_J"])
    assert paths["chosen_seed"] == best["seed"] == d["params"]["seed"]
    assert d["R_mm"] == best["R_mm"] and d["energy"]["total"] == pytest.approx(best["energy_total_J"], rel=1e-12)
    distinct = []
    for s in seeds:
        if not any(abs(s["energy_total_J"] - e) <= PATH_SAME_E * abs(e) and abs(s["R_mm"] - r) <= PATH_SAME_R * r
                   for e, r in distinct):
            distinct.append((s["energy_total_J"], s["R_mm"]))
    assert paths["n_equilibria"] == len(distinct)
    Rs = [s["R_mm"] for s in seeds]
    assert paths["R_mm_range"] == [min(Rs), max(Rs)]
    assert paths["R_spread"] == pytest.approx((max(Rs) - min(Rs)) / d["R_mm"])
    assert any("depends on the folding path" in w for w in d["warnings"]) == (paths["R_spread"] > PATH_RTOL)
    assert json.loads((out / "result.json").read_text())["paths"] == paths
    assert not list(out.glob("checkpoint-*"))  # every seed's stages removed once the results are written
    # one seed: the key is there, null
    assert main(argv) == 0 and json.loads(capsys.readouterr().out)["paths"] is None


def test_seeds_need_one_mesh(capsys):
    """--resolution auto may pick another mesh per seed, whose energies do not compare."""
    assert main(["--N", "3", "--l-mm", "12", "--w-mm", "10", "--seeds", "2", "--json"]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith("error:") and "--resolution" in err


def test_a_seed_that_does_not_converge_is_named_and_passed_over():
    from accordion.pattern import Pattern
    from sim.cli import paths_record
    from sim.simulate import simulate

    p = Pattern(N=3, l=12.0, w=10.0)
    failed = simulate(p, h_mm=5.0, seed=0, max_iter=1)
    ok = simulate(p, h_mm=5.0, seed=1)
    assert not failed.success and ok.success
    rec, warnings = paths_record([(0, failed), (1, ok)], 1)
    assert rec["n_equilibria"] == 1 and rec["R_spread"] == 0.0
    assert rec["seeds"][0]["converged"] is False and rec["seeds"][0]["R_mm"] is None
    assert rec["seeds"][0]["energy_total_J"] is None
    assert any("seed(s) 0 did not converge" in w for w in warnings)
    # two different equilibria (a stand-in: the same sheet with its creases twice as stiff
    # ends in another state) are counted apart, and an R spread above PATH_RTOL is warned about
    other = simulate(p, h_mm=5.0, seed=2, k=2 * ok.model.k)
    R1, R2 = (paths_record([(s, r)], s)[0]["seeds"][0]["R_mm"] for s, r in ((1, ok), (2, other)))
    assert abs(R2 / R1 - 1) > 0.01
    chosen = 1 if ok.energy["total"] < other.energy["total"] else 2
    rec, warnings = paths_record([(1, ok), (2, other)], chosen)
    assert rec["n_equilibria"] == 2 and rec["R_mm_range"] == [min(R1, R2), max(R1, R2)]
    assert any("depends on the folding path: 2 equilibria" in w for w in warnings)


def test_a_failed_seed_is_passed_over_and_all_failed_is_exit_3(monkeypatch, capsys):
    """The first seed folded with --max-iter 1 (a real folding that stops unconverged): the
    result is the second seed's, with a warning naming the first; every seed failing exits 3
    with an error naming each."""
    import sys

    import sim.cli  # noqa: F401  (the module, for its _solve)

    module = sys.modules["sim.cli"]
    solve = module._solve

    def first_stops_early(pattern, args, half):
        if args.seed != 5:
            return solve(pattern, args, half)
        keep, args.max_iter = args.max_iter, 1
        try:
            return solve(pattern, args, half)
        finally:
            args.max_iter = keep

    monkeypatch.setattr(module, "_solve", first_stops_early)
    argv = ["--N", "3", "--l-mm", "12", "--w-mm", "10", "--h-mm", "5", "--json", "--seeds", "2", "--seed", "5"]
    assert main(argv) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["params"]["seed"] == 6 and d["paths"]["chosen_seed"] == 6
    assert [s["converged"] for s in d["paths"]["seeds"]] == [False, True]
    assert any("seed(s) 5 did not converge" in w for w in d["warnings"])
    monkeypatch.setattr(module, "_solve", solve)
    assert main(argv + ["--max-iter", "1"]) == 3
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "none of the imperfection seeds 5-6 converged" in err and "seed 5:" in err and "seed 6:" in err


def test_seeds_of_a_flat_sheet_report_no_radius_and_no_spread(capsys):
    """At Psi0 = 179.9999 deg the crease is straight within its uncertainty: R is null for
    every seed as in the result, and no spread is computed from the huge fitted radii."""
    argv = ["--N", "3", "--l-mm", "12", "--w-mm", "10", "--h-mm", "5", "--psi0-deg", "179.9999", "--json",
            "--seeds", "2"]
    assert main(argv) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["R_mm"] is None and [s["R_mm"] for s in d["paths"]["seeds"]] == [None, None]
    assert d["paths"]["R_spread"] is None and d["paths"]["R_mm_range"] is None
    assert not any("depends on the folding path" in w for w in d["warnings"])


@pytest.mark.parametrize("extra, message", [
    ([], "--crease-band needs --holes"),
    (["--holes", "--k-N", "0.01"], "--k-N cannot be given"),
    (["--holes", "--resolution", "coarse"], "needs a shell mesh"),
    (["--holes", "--thermal-creases"], "is not modelled"),
])
def test_crease_band_refusals_exit_2(capsys, extra, message):
    argv = ["--N", "3", "--l-mm", "12", "--w-mm", "10", "--t-mm", "0.3", "--crease-band", "--json", "--quiet"]
    assert main(argv + extra) == 2
    captured = capsys.readouterr()
    assert captured.err.startswith("error: ") and message in captured.err
    assert json.loads(captured.out) == {"error": captured.err.strip()[len("error: "):], "exit_code": 2}


def test_crease_band_folds_and_says_so(capsys):
    """--crease-band --holes at medium: the band-aligned mesh from flat, R finite, the model
    named in params; its psi_edge reads the band's opening angle at the free edges."""
    argv = ["--N", "3", "--l-mm", "12", "--w-mm", "10", "--t-mm", "0.3", "--crease-band", "--holes",
            "--resolution", "medium", "--json", "--quiet"]
    assert main(argv) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["converged"] and np.isfinite(d["R_mm"]) and d["R_mm"] > 0
    assert d["params"]["crease_model"] == "band" and d["params"]["holes"] is True
    assert d["energy"]["crease_central"] > 0 and d["energy"]["crease_transverse"] > 0
    psi = np.array(list(d["psi_edge_deg"].values()), float)
    assert psi.shape == (3, 2) and np.all((psi > 60) & (psi < 180))
