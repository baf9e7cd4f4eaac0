"""Faults: a batch killed at random moments and restarted loses no finished record and
duplicates none; results are written atomically."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import pytest

from photo.synthetic import PhotoCase, make_photo_case

from .conftest import RECORDS

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def photo_batch(tmp_path_factory):
    d = tmp_path_factory.mktemp("batch")
    paths = []
    for i in range(4):
        img, _ = make_photo_case(PhotoCase(N=9, width=900, height=675, seed=i))
        p = d / f"p{i}.png"
        cv2.imwrite(str(p), img)
        paths.append(p)
    return d, paths


def _cmd(paths, out):
    return [sys.executable, "-m", "photo.cli", *map(str, paths), "--N", "9", "--out", str(out)]


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_photo_batch_killed_and_resumed(photo_batch, tmp_path, sig):
    d, paths = photo_batch
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(_cmd(paths, out), cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    # kill once the first per-image result exists (a random later moment would do too)
    t0 = time.time()
    while not (out / "p0_result.json").exists() and time.time() - t0 < 120:
        time.sleep(0.05)
    proc.send_signal(sig)
    rc = proc.wait(timeout=60)
    finished_before = {p.name for p in out.glob("p*_result.json")}
    assert finished_before, "nothing finished before the kill"
    leftovers = [p.name for p in out.iterdir() if p.name.endswith(".tmp") or ".partial" in p.name]
    if sig == signal.SIGTERM:
        # SIGTERM is caught: temporary files are removed and the documented message is printed
        assert rc in (0, 128 + signal.SIGTERM), rc
        assert not leftovers, f"temporary files left after SIGTERM: {leftovers}"
    else:
        # nothing survives SIGKILL; a temporary file may remain, but only a hidden one
        assert all(n.startswith(".") for n in leftovers), leftovers
    for p in out.iterdir():
        if p.suffix == ".json" and not p.name.startswith("."):
            json.loads(p.read_text())  # every finished file present is complete
    res = subprocess.run(_cmd(paths, out), cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-800:]
    stale = [p.name for p in out.iterdir() if p.name.endswith(".tmp") or ".partial" in p.name]
    assert not stale, f"the resumed run left temporary files of the killed one: {stale}"
    resumed = res.stderr.count("already analysed (resumed)")
    assert resumed >= len(finished_before)
    with open(out / "results.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert sorted(Path(r["image"]).name for r in rows) == sorted(p.name for p in paths)  # each exactly once
    assert all(r["status"] == "ok" for r in rows)
    RECORDS.append({"command": "photo.cli", "category": "faults", "case": f"batch of 4 killed by {sig.name} after "
                    f"{len(finished_before)} image(s), rerun", "expected": "0", "exit": res.returncode,
                    "message": f"{resumed} resumed, {len(rows)} rows, none twice", "outcome": "pass"})


def test_compare_batch_killed_and_resumed(photo_batch, tmp_path):
    import shutil

    d, paths = photo_batch
    for p in paths[:3]:
        shutil.copy(p, tmp_path / p.name)
    (tmp_path / "exps.csv").write_text("file,N,l_mm,w_mm\n" + "".join(f"{p.name},9,60,14.3\n" for p in paths[:3]))
    out = tmp_path / "out"
    # one (coarse) simulation of the rows' pattern for every row: fast; a --sim of another
    # pattern is refused since 2026-12-13
    from accordion.pattern import Pattern
    from compare.simulation import run_simulation

    s = run_simulation(Pattern.from_mm_deg(9, 60.0, 14.3), "coarse")
    assert s is not None
    sim = tmp_path / "sim.json"
    sim.write_text(json.dumps(s.summary, default=float))
    cmd = [sys.executable, "-m", "compare.cli", str(tmp_path / "exps.csv"), "--batch", "--sim", str(sim),
           "--out", str(out)]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = time.time()
    while not (out / "row_0001.json").exists() and time.time() - t0 < 180:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=60)
    done = len(list(out.glob("row_*.json")))
    assert done >= 1
    res = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode in (0, 3), res.stderr[-500:]
    assert res.stderr.count("already compared (resumed)") >= done
    with open(out / "batch.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["file"] for r in rows] == [p.name for p in paths[:3]]
    RECORDS.append({"command": "compare.cli", "category": "faults", "case": f"--batch of 3 killed by SIGKILL after "
                    f"{done} row(s), rerun", "expected": "0/3", "exit": res.returncode,
                    "message": f"{done} resumed, {len(rows)} rows, none twice", "outcome": "pass"})


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_simulation_killed_and_resumed(tmp_path, sig):
    """simulate-accordion --out killed part way resumes from its last finished stage when run
    again, and ends in the uninterrupted run's equilibrium (sim/checkpoint.py)."""
    from sim.cli import main

    argv = ["--N", "5", "--l-mm", "30", "--w-mm", "14.3", "--psi0-deg", "140", "--h-mm", str(14.3 / 1.5),
            "--json"]
    ref_dir, out = tmp_path / "ref", tmp_path / "out"
    assert main(argv + ["--out", str(ref_dir)]) == 0
    ref = json.loads((ref_dir / "result.json").read_text())
    cmd = [sys.executable, "-m", "sim.cli", *argv, "--out", str(out)]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    t0 = time.time()
    while not list(out.glob("checkpoint-*.npz")) and time.time() - t0 < 120 and proc.poll() is None:
        time.sleep(0.02)
    proc.send_signal(sig)
    err = proc.communicate(timeout=60)[1]
    rc = proc.returncode
    assert rc != 0, "the run finished before the signal"  # (9 stages, > 1 s, follow the first checkpoint)
    assert rc in ((-signal.SIGKILL,) if sig == signal.SIGKILL else (128 + signal.SIGTERM,)), (rc, err[-300:])
    if sig == signal.SIGTERM:
        assert "rerun the same command to resume" in err.strip().splitlines()[-1]
    assert not (out / "result.json").exists()
    res = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-800:]
    d = json.loads(res.stdout)
    assert "resuming from the checkpoint" in res.stderr and d["resumed"]["stages_done"] >= 1
    assert d["R_mm"] == ref["R_mm"] and d["energy"] == ref["energy"]
    assert d["newton_iterations"] == ref["newton_iterations"]
    assert not list(out.glob("checkpoint-*")) and not [p for p in out.iterdir() if p.name.endswith(".tmp")]
    RECORDS.append({"command": "sim.cli", "category": "faults",
                    "case": f"simulate-accordion --out killed by {sig.name} after stage "
                    f"{d['resumed']['stages_done']} of 10, rerun", "expected": "0", "exit": res.returncode,
                    "message": "resumed; R, energies and iterations equal to the uninterrupted run's",
                    "outcome": "pass"})
