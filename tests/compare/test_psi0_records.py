"""compare-accordion --fit-psi0 --db: sweep records of the same pattern and mesh are the
bracketing grid, the Brent refinements are stored back, and a second fit simulates nothing."""

import json

import pytest

from accordion.pattern import Pattern
from compare.cli import main as compare_main
from compare.simulation import run_simulation
from sim.sweep import open_db, records
from sim.sweep_cli import main as sweep_main

H = 10 / 1.5
PSI_TRUE = 130.0


def test_fit_reuses_and_extends_the_sweep_records(tmp_path, capsys):
    db = tmp_path / "s.sqlite"
    grid = f"N=3;l_mm=12;w_mm=10;resolution=medium;h_mm={H};psi0_deg=80,100,120,140,160,175"
    assert sweep_main(["--grid", grid, "--db", str(db), "--json", "--quiet"]) == 0
    capsys.readouterr()
    sim = run_simulation(Pattern.from_mm_deg(3, 12.0, 10.0, psi0_deg=PSI_TRUE), "medium", h_mm=H)
    exp = {**sim.summary, "n_vertices": 3}  # an analyze-scan-like result of the true shape
    (tmp_path / "exp.json").write_text(json.dumps(exp))
    argv = [str(tmp_path / "exp.json"), "--N", "3", "--l-mm", "12", "--w-mm", "10", "--h-mm", str(H),
            "--fit-psi0", "--psi0-range", "80,175", "--db", str(db), "--json", "--quiet"]
    assert compare_main(argv) == 0
    first = json.loads(capsys.readouterr().out)
    fit = first["psi0_fit"]
    assert fit["records_reused"] == 6
    # Brent only (measured 4, 7 since the half model is checked against the full one): the grid
    # of 6 came from the records
    assert 1 <= fit["simulations_run"] <= 8
    assert first["psi0_eff_deg"] == pytest.approx(PSI_TRUE, abs=0.5)
    con = open_db(db)
    n_records = len(records(con, None))
    con.close()
    assert n_records == 6 + fit["simulations_run"]  # the refinements were stored
    assert compare_main(argv) == 0
    second = json.loads(capsys.readouterr().out)
    assert second["psi0_fit"]["records_reused"] == n_records
    assert second["psi0_fit"]["simulations_run"] == 0  # the refinements bracket the root within xtol
    assert second["psi0_eff_deg"] == pytest.approx(first["psi0_eff_deg"], abs=0.1)
