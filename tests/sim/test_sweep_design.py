"""sweep-accordion and design-accordion (coarse simulations, small N)."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from sim.design_cli import main as design_main
from sim.sweep import expand_grid, open_db, param_key, records, run_sweep
from sim.sweep_cli import main as sweep_main

ROOT = Path(__file__).resolve().parents[2]
GRID = "N=3;l_mm=20,30,45;w_mm=14.3"


def test_grid_and_keys():
    sets = expand_grid("N=3,5;l_mm=20,30;w_mm=14.3;psi0_deg=90")
    assert len(sets) == 4 and len({param_key(s) for s in sets}) == 4
    assert param_key({"N": 3, "l_mm": 20, "w_mm": 14.3}) == param_key({"w_mm": "14.3", "N": "3", "l_mm": 20.0})
    with pytest.raises(ValueError, match="unknown"):
        expand_grid("N=3;l_mm=20;w_mm=10;colour=red")


def test_element_size_is_a_parameter_of_its_own():
    from sim.sweep import canonical, run_one

    base = {"N": 3, "l_mm": 10, "w_mm": 10, "resolution": "medium"}
    assert canonical({**base, "h_mm": ""})["h_mm"] is None
    assert canonical({**base, "h_mm": "6.5"})["h_mm"] == 6.5
    assert param_key({**base, "h_mm": 6.5}) != param_key(base) != param_key({**base, "h_mm": 10})
    a, b = run_one({**base, "h_mm": 10.0}), run_one({**base, "h_mm": 5.0})
    assert a["status"] == b["status"] == "ok"
    assert a["result"]["params"]["h_mm"] == 10.0 and a["result"]["resolution"] == "h_mm"
    assert b["result"]["n_dofs"] > a["result"]["n_dofs"]  # the element size reached the mesh


def test_the_imperfection_seed_is_a_parameter_and_old_records_keep_their_keys():
    """seed (2026-12-14) is left out of the key at its neutral value 0, so every record of
    the committed reproduction sweep (docs/figures/sweep.sqlite, made before it existed)
    keeps its key and reads as seed 0; another seed is another run, folded with that seed."""
    import sqlite3

    from accordion.pattern import Pattern
    from sim.observables import measure_R
    from sim.simulate import simulate
    from sim.sweep import canonical, records, run_one

    con = sqlite3.connect(ROOT / "docs" / "figures" / "sweep.sqlite")
    recs = records(con, status=None)
    assert len(recs) > 100 and all(param_key(r["params"]) == r["key"] for r in recs)
    assert all(r["params"]["seed"] == 0 for r in recs)
    base = {"N": 5, "l_mm": 20.0, "w_mm": 10.0}
    assert canonical(base)["seed"] == 0 and param_key({**base, "seed": "0"}) == param_key(base)
    assert param_key({**base, "seed": 1}) != param_key(base)
    rec = run_one({**base, "seed": 3})
    assert rec["status"] == "ok" and rec["params"]["seed"] == 3
    R = measure_R(simulate(Pattern(N=5, l=20.0, w=10.0), "coarse", seed=3))[0].R
    assert rec["result"]["R_mm"] == pytest.approx(R, rel=1e-9)
    assert rec["result"]["software"]["packages"]["numpy"] == np.__version__


def test_small_sweep_and_rerun_skips(tmp_path, capsys):
    db = tmp_path / "s.sqlite"
    assert sweep_main(["--grid", GRID, "--db", str(db), "--json", "--quiet"]) == 0
    first = json.loads(capsys.readouterr().out)
    assert first["ran"] == 3 and first["ok"] == 3
    assert sweep_main(["--grid", GRID, "--db", str(db), "--json", "--quiet"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["ran"] == 0 and again["skipped"] == 3
    recs = records(open_db(db))
    assert all(r["result"]["converged"] and r["result"]["R_mm"] > 0 for r in recs)


def test_sigkill_mid_sweep_then_rerun_every_point_once(tmp_path):
    db = tmp_path / "k.sqlite"
    grid = "N=3;l_mm=20,25,30,35,40,45;w_mm=14.3"
    cmd = [sys.executable, "-m", "sim.sweep_cli", "--grid", grid, "--db", str(db), "--quiet"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = time.time()
    n = 0
    while time.time() - t0 < 120:
        time.sleep(0.2)
        if db.exists():
            try:
                with sqlite3.connect(db) as c:
                    n = c.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
            except sqlite3.OperationalError:
                n = 0
        if n >= 2:
            break
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert 1 <= n < 6, f"{n} records at the kill"
    res = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-500:]
    with sqlite3.connect(db) as c:
        keys = [k for (k,) in c.execute("SELECT key FROM runs")]
        assert c.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    expected = {param_key(p) for p in expand_grid(grid)}
    assert Counter(keys) == Counter(expected)  # every point exactly once


def test_dask_local_cluster_gives_identical_records(tmp_path):
    distributed = pytest.importorskip("distributed", reason="dask[distributed] is in the test extra")
    sets = expand_grid("N=3;l_mm=20,30;w_mm=14.3")
    local = open_db(tmp_path / "local.sqlite")
    run_sweep(local, sets, workers=2)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as lc:
        remote = open_db(tmp_path / "dask.sqlite")
        stats = run_sweep(remote, sets, dask_address=lc.scheduler_address)
    assert stats["ran"] == 2

    def table(con):
        return {r["key"]: (r["params"], r["status"], r["result"]) for r in records(con, status=None)}

    a, b = table(local), table(remote)
    assert a.keys() == b.keys()
    for k in a:
        pa, sa, ra = a[k]
        pb, sb, rb = b[k]
        assert pa == pb and sa == sb
        for key in ("time_linear_solver_s", "time_assembly_s", "time_stability_s"):  # wall times differ, physics not
            ra.pop(key, None)
            rb.pop(key, None)
        assert ra == rb


def test_design_hits_a_reachable_target(tmp_path, capsys):
    db = tmp_path / "d.sqlite"
    # a reachable target: the R of an actual simulation at l = 33 mm
    run_sweep(open_db(db), expand_grid("N=3;l_mm=33;w_mm=14.3"))
    target = records(open_db(db))[0]["result"]["R_mm"]
    code = design_main(["--target-R-mm", str(target), "--N", "3", "--w-mm", "14.3", "--l-range", "18,60",
                        "--db", str(db), "--json", "--quiet"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0, out
    assert abs(out["R_mm"] / target - 1) < 0.05
    assert out["proposal"]["N"] == 3


def test_design_unreachable_target_exit_3(tmp_path, capsys):
    code = design_main(["--target-R-mm", "1e6", "--N", "3", "--w-mm", "14.3", "--l-range", "20,30", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 3 and "not reachable" in out["error"]
