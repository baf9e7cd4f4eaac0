"""simulate-accordion and compare-accordion through invalid and extreme values."""

from __future__ import annotations

import json
import time

import pytest

from compare.cli import main as compare_main
from sim.cli import main as sim_main
from sim.design_cli import main as design_main
from sim.sweep_cli import main as sweep_main

from .conftest import ROOT, run_cli


@pytest.mark.parametrize("flags,case,expect", [
    (["--N", "0", "--l-mm", "10", "--w-mm", "10"], "N = 0", {2}),
    (["--N", "3", "--l-mm", "-5", "--w-mm", "10"], "negative length", {2}),
    (["--N", "3", "--l-mm", "10", "--w-mm", "nan"], "NaN width", {2}),
    (["--N", "3", "--l-mm", "10", "--w-mm", "10", "--psi0-deg", "0"], "Psi0 = 0", {2}),
    (["--N", "3", "--l-mm", "10", "--w-mm", "10", "--psi0-deg", "200"], "Psi0 > 180", {2}),
    (["--N", "3", "--l-mm", "10", "--w-mm", "10", "--nu", "0.7"], "nu >= 0.5", {2}),
    (["--N", "3", "--l-mm", "10", "--w-mm", "10", "--t-mm", "20"], "t thicker than the faces", {2}),
    (["--N", "2", "--l-mm", "10", "--w-mm", "10", "--model", "half"], "half model with even N", {2}),
    (["--l-mm", "10", "--w-mm", "10"], "missing --N", {2}),
])
def test_simulate_invalid_values(flags, case, expect):
    run_cli(sim_main, [*flags, "--resolution", "coarse"], [], category="invalid values",
            case=f"simulate-accordion: {case}", expect=expect)


def test_simulate_flat_sheet_gives_null_R():
    code, o, _ = run_cli(sim_main, ["--N", "3", "--l-mm", "10", "--w-mm", "10", "--psi0-deg", "180",
                                    "--resolution", "coarse"], [], category="extreme values",
                         case="simulate-accordion: Psi0 = 180 (flat)", expect={0})
    r = json.loads(o)
    assert r["R_mm"] is None and abs(r["curvature_per_mm"]) < 1e-9


def test_simulate_extreme_aspect_ratio_is_bounded_in_time():
    t0 = time.perf_counter()
    run_cli(sim_main, ["--N", "3", "--l-mm", "1000", "--w-mm", "1", "--resolution", "coarse", "--timeout", "10"],
            [], category="limits", case="simulate-accordion: l/w = 1000 with --timeout 10", expect={0, 3})
    assert time.perf_counter() - t0 < 60


def test_simulate_max_iter_reports_non_convergence():
    run_cli(sim_main, ["--N", "5", "--l-mm", "30", "--w-mm", "10", "--resolution", "coarse", "--max-iter", "1"],
            [], category="limits", case="simulate-accordion: --max-iter 1", expect={3})


@pytest.mark.parametrize("content,case", [
    (None, "missing experiment"), ("", "empty JSON"), ("[1, 2]", "JSON array"),
    ('{"error": "x", "exit_code": 3}', "a failed analysis's JSON"), ('{"R_mm": 5}', "JSON without a crease"),
])
def test_compare_bad_experiment(tmp_path, content, case):
    p = tmp_path / "exp.json"
    if content is not None:
        p.write_text(content)
    run_cli(compare_main, [p, "--N", "5", "--l-mm", "20", "--w-mm", "14"], [p] if p.exists() else [],
            category="bad input", case=f"compare-accordion: {case}", expect={2})


def test_compare_bad_sim_and_pattern(tmp_path):
    exp = tmp_path / "exp.json"
    exp.write_text(json.dumps({"crease_px": [[0, 0], [1, 1], [2, 0]], "R_mm": 10.0, "px_per_mm": 1.0}))
    bad = tmp_path / "sim.json"
    bad.write_text('{"nothing": 1}')
    run_cli(compare_main, [exp, "--N", "5", "--l-mm", "20", "--w-mm", "14", "--sim", bad], [exp, bad],
            category="bad input", case="compare-accordion: --sim not a simulation", expect={2})
    # no --N/--l-mm/--w-mm, no <name>.pattern.json and no --sim to take the pattern from (with
    # the bad --sim of above the --sim's own error came first, and the row said so)
    run_cli(compare_main, [exp], [exp], category="bad input",
            case="compare-accordion: no pattern anywhere", expect={2})
    (tmp_path / "exp.pattern.json").write_text('{"N": "seven", "l_mm": 20, "w_mm": 14}')
    run_cli(compare_main, [exp, "--sim", bad], [exp, bad], category="untrusted files",
            case="compare-accordion: malformed pattern metadata", expect={2})
    good = ROOT / "sample_data" / "sim_N7_l80" / "result.json"
    (tmp_path / "exp.pattern.json").write_text('{"N": 7, "l_mm": 80, "w_mm": 14.3, "path": "../../../etc/passwd"}')
    run_cli(compare_main, [exp, "--sim", good], [exp, good], category="untrusted files",
            case="compare-accordion: metadata naming a path outside (not followed)", expect={0})
    run_cli(compare_main, [exp, "--N", "5", "--l-mm", "20", "--w-mm", "14", "--fit-psi0", "--psi0-range", "9,x"],
            [exp], category="invalid values", case="compare-accordion: malformed --psi0-range", expect={2})


@pytest.mark.parametrize("grid,case", [
    ("N=3;l_mm=20", "grid without w_mm"), ("N=3;l_mm=20;w_mm=10;colour=red", "unknown parameter"),
    ("N=three;l_mm=20;w_mm=10", "non-numeric N"), ("N=3;l_mm=;w_mm=10", "empty axis"), ("garbage", "no '='"),
])
def test_sweep_bad_grid(tmp_path, grid, case):
    run_cli(sweep_main, ["--grid", grid, "--db", tmp_path / "s.sqlite"], [], category="invalid values",
            case=f"sweep-accordion: {case}", expect={2})


def test_sweep_bad_db_and_list(tmp_path):
    notdb = tmp_path / "x.sqlite"
    notdb.write_bytes(b"this is not a database" * 100)
    run_cli(sweep_main, ["--grid", "N=3;l_mm=20;w_mm=14.3", "--db", notdb], [notdb], category="bad input",
            case="sweep-accordion: --db is not SQLite", expect={2})
    lst = tmp_path / "runs.csv"
    lst.write_text("N,l_mm\n3,20\n")
    run_cli(sweep_main, ["--list", lst, "--db", tmp_path / "s.sqlite"], [lst], category="bad input",
            case="sweep-accordion: --list missing w_mm", expect={2})
    run_cli(sweep_main, ["--list", tmp_path / "missing.csv", "--db", tmp_path / "s.sqlite"], [],
            category="bad input", case="sweep-accordion: --list missing file", expect={2})


def test_sweep_invalid_pattern_is_recorded_not_crashed(tmp_path):
    code, o, _ = run_cli(sweep_main, ["--grid", "N=3;l_mm=0.5;w_mm=14.3", "--db", tmp_path / "s.sqlite"], [],
                         category="invalid values", case="sweep-accordion: a run with an invalid pattern "
                         "(l < 2 S0) is recorded as invalid", expect={0})
    assert json.loads(o)["failed"] == 1


@pytest.mark.parametrize("flags,case", [
    (["--target-R-mm", "-5", "--N", "3", "--w-mm", "10"], "negative target"),
    (["--target-R-mm", "50", "--N", "3", "--w-mm", "10", "--l-range", "30,20"], "reversed --l-range"),
    (["--target-R-mm", "50", "--N", "3", "--w-mm", "10", "--psi0-deg", "200"], "Psi0 > 180"),
    (["--target-R-mm", "50", "--w-mm", "10"], "missing --N"),
])
def test_design_invalid(flags, case):
    run_cli(design_main, flags, [], category="invalid values", case=f"design-accordion: {case}", expect={2})
