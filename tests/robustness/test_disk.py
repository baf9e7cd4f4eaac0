"""A full disk or a read-only output folder is reported (exit 3 / exit 2 with an
error: line), never ignored.  Uses small tmpfs mounts (needs root with mount rights,
as on this project's machines; skipped with a reason elsewhere)."""

from __future__ import annotations

import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

from accordion.measure_cli import main as measure_main
from accordion.synthetic import kinked_crease

from .conftest import run_cli


def _mount(path: Path, opts: str) -> bool:
    path.mkdir(parents=True, exist_ok=True)
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", opts, "tmpfs", str(path)], capture_output=True)
    return r.returncode == 0


@pytest.fixture
def points(tmp_path):
    c = kinked_crease(9, 14.0, math.radians(7), noise=0.01, rng=np.random.default_rng(0))
    p = tmp_path / "c.csv"
    np.savetxt(p, c.points, delimiter=",")
    return p


@pytest.fixture
def mounted(tmp_path):
    made = []

    def make(name, opts):
        d = tmp_path / name
        if not _mount(d, opts):
            pytest.skip("cannot mount a tmpfs here (needs root with mount rights)")
        made.append(d)
        return d

    yield make
    for d in made:
        subprocess.run(["umount", str(d)], capture_output=True)


def test_disk_full_is_reported(points, mounted):
    full = mounted("full", "size=8k")
    code, o, e = run_cli(measure_main, [points, "--out", full], [points], category="faults",
                         case="--out on a full disk (8 kB tmpfs)", expect={3})
    assert "No space left" in e or "cannot write" in e


def test_read_only_out_is_reported(points, mounted):
    ro = mounted("ro", "ro,size=64k")
    code, o, e = run_cli(measure_main, [points, "--out", ro], [points], category="faults",
                         case="--out on a read-only file system", expect={2})
    assert "not writable" in e
