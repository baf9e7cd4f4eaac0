"""The command-line contract (shared/CONVENTIONS.md) through measure-crease."""

import hashlib
import json
import math

import numpy as np
import pytest

from accordion.measure_cli import main
from accordion.synthetic import kinked_crease


@pytest.fixture
def crease_csv(tmp_path):
    c = kinked_crease(9, 20.0, math.radians(7), noise=0.01, rng=np.random.default_rng(0))
    p = tmp_path / "crease.csv"
    np.savetxt(p, c.points, delimiter=",", header="x_mm,y_mm", comments="")
    return p, c


def _run(argv, capsys):
    code = main(argv)
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def test_json_success(crease_csv, capsys):
    p, c = crease_csv
    code, out, err = _run([str(p), "--json", "--N", "9", "--w-mm", "20", "--towards", "0,-1"], capsys)
    assert code == 0, err
    data = json.loads(out)  # exactly one JSON object
    for key in ("R_mm", "R_mm_ci95", "curvature_per_mm", "R_vertex_mm", "turning_angles_deg",
                "kappa_discrete_per_mm", "arc_angle_deg", "warnings", "elapsed_s", "plane_normal"):
        assert key in data
    assert data["plane_normal"] is None
    assert data["R_vertex_mm"] == pytest.approx(c.R_vertex, rel=1e-3)
    assert data["curvature_per_mm"] > 0


def test_out_writes_files_and_refuses_foreign_files(crease_csv, capsys, tmp_path):
    p, _ = crease_csv
    out = tmp_path / "res"
    code, _, err = _run([str(p), "--out", str(out), "--quiet"], capsys)
    assert code == 0, err
    assert (out / "result.json").is_file() and (out / "fit.png").stat().st_size > 1000
    # a rerun may replace its own files
    assert _run([str(p), "--out", str(out), "--quiet"], capsys)[0] == 0
    # but never a file creaselab did not write
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "result.json").write_text("precious")
    code, out_text, err = _run([str(p), "--out", str(foreign), "--json"], capsys)
    assert code == 2
    assert err.startswith("error:") and err.count("\n") == 1
    assert json.loads(out_text)["exit_code"] == 2
    assert (foreign / "result.json").read_text() == "precious"


def test_input_never_modified_even_as_out(crease_csv, capsys):
    p, _ = crease_csv
    before = hashlib.sha256(p.read_bytes()).hexdigest()
    code, _, err = _run([str(p), "--out", str(p.parent)], capsys)
    assert code == 0
    assert hashlib.sha256(p.read_bytes()).hexdigest() == before


@pytest.mark.parametrize(
    "content,code",
    [(None, 2), ("", 2), ("x,y\n1,2\n", 2), ("a,b\n1,zz\n", 2), ("1,2,3,4\n5,6,7,8\n9,1,2,3\n", 2)],
)
def test_bad_input_exit_2_one_error_line(tmp_path, capsys, content, code):
    p = tmp_path / "pts.csv"
    if content is not None:
        p.write_text(content)
    rc, out, err = _run([str(p), "--json"], capsys)
    assert rc == code
    assert err.startswith("error:") and err.count("\n") == 1 and "Traceback" not in err
    assert json.loads(out) == {"error": err[len("error: "):].strip(), "exit_code": code}


def test_bad_flag_value_exit_2(crease_csv, capsys):
    p, _ = crease_csv
    rc, _, err = _run([str(p), "--N", "-3"], capsys)
    assert rc == 2 and err.startswith("error:")
    rc, _, err = _run([str(p), "--towards", "0,nan"], capsys)
    assert rc == 2 and err.startswith("error:")


def test_npy_and_json_inputs(tmp_path, capsys):
    c = kinked_crease(5, 10.0, math.radians(10))
    np.save(tmp_path / "c.npy", c.points)
    (tmp_path / "c.json").write_text(json.dumps({"crease_points": c.points.tolist()}))
    for name in ("c.npy", "c.json"):
        rc, out, err = _run([str(tmp_path / name), "--json"], capsys)
        assert rc == 0, err
        assert json.loads(out)["n_vertices"] == 5


def test_help_exits_zero(capsys):
    assert main(["--help"]) == 0
    assert "usage" in capsys.readouterr().out


@pytest.mark.parametrize("signalled, code, message", [("term", 143, "terminated (SIGTERM)"),
                                                      ("int", 130, "interrupted")])
def test_a_signal_inside_a_compiled_kernel_is_reported_as_the_signal(capsys, signalled, code, message):
    """A signal that arrives inside a numba kernel surfaces as a SystemError whose cause is
    the signal's exception (outside check, 2026-12-13: exit 3 "internal error (SystemError:
    CPUDispatcher(...) returned a result with an exception set)")."""
    from accordion import cli

    def handler(args, out):
        try:
            raise cli._Terminated() if signalled == "term" else KeyboardInterrupt()
        except BaseException as exc:
            raise SystemError("CPUDispatcher(<function k>) returned a result with an exception set") from exc

    rc = cli.run(cli.make_parser("t", "t"), handler, ["--json"])
    cap = capsys.readouterr()
    assert rc == code
    assert json.loads(cap.out) == {"error": json.loads(cap.out)["error"], "exit_code": code}
    assert cap.err.strip().splitlines()[-1].startswith(f"error: {message}")


def test_flags_are_not_abbreviated(crease_csv, capsys):
    """argparse would take --jso for --json, which run()'s literal check does not see."""
    assert main([str(crease_csv), "--jso"]) == 2
    assert capsys.readouterr().err.startswith("error: unrecognized arguments: --jso")


@pytest.mark.parametrize("resumable", [False, True])
def test_sigterm_says_resume_only_where_the_command_resumes(capsys, resumable):
    """Outside check (2026-12-13): simulate-accordion said 'rerun the same command to
    resume' on SIGTERM, but it cannot resume; only batches (photo, compare, sweep) do."""
    from accordion import cli

    def handler(args, out):
        raise cli._Terminated()

    assert cli.run(cli.make_parser("t", "t"), handler, [], resumable=resumable) == 143
    line = capsys.readouterr().err.strip().splitlines()[-1]
    assert line.startswith("error: terminated (SIGTERM)") and (("resume" in line) == resumable)
