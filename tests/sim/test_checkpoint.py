"""Stage checkpoints (sim/checkpoint.py): a folding stopped after a stage resumes from it and
ends in the uninterrupted run's equilibrium, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from accordion.pattern import Pattern
from sim import simulate
from sim.checkpoint import Checkpoint, pack, run_key, unpack


class Stop(Exception):
    """Stands for a kill right after a checkpoint was written."""


def _store(stop_after: int | None = None):
    files: dict[str, bytes] = {}
    saves = []

    def save(name, data):
        files[name] = data
        saves.append(name)
        if stop_after is not None and len(saves) == stop_after:
            raise Stop

    return files, Checkpoint(files.get, save)


# N=5 l=30 w=14.3 at Psi0 = 140 deg, h = w/1.5: the half model's symmetric state is a saddle
# of the whole sheet at 60%/60% (stage 6), where the folding goes on in the full model
# (tests/sim/test_simulate.py); stops before and after that switch
PATTERN = Pattern.from_mm_deg(5, 30.0, 14.3, psi0_deg=140.0)
KW = {"h_mm": 14.3 / 1.5}


@pytest.fixture(scope="module")
def uninterrupted():
    res = simulate(PATTERN, **KW)
    assert res.success and res.symmetry["broken"] and res.saddle_escapes >= 2
    return res


@pytest.mark.parametrize("stop_after", [3, 7])
def test_a_stopped_folding_resumes_to_the_same_equilibrium(uninterrupted, stop_after):
    files, ck = _store(stop_after)
    with pytest.raises(Stop):
        simulate(PATTERN, checkpoint=ck, **KW)
    assert len(files) == 1
    files2, _ = _store()
    files2.update(files)
    res = simulate(PATTERN, checkpoint=Checkpoint(files2.get, files2.__setitem__), **KW)
    ref = uninterrupted
    assert res.resumed["stages_done"] == stop_after and res.resumed["of"] == 10
    assert res.model.is_half == ref.model.is_half and len(res.x) == len(ref.x)
    assert np.array_equal(res.x, ref.x)
    assert res.energy == ref.energy
    # the bookkeeping carries over: the same counts, stage log and checks as without a stop
    assert res.newton_iterations == ref.newton_iterations and res.saddle_escapes == ref.saddle_escapes
    assert res.stages == ref.stages and res.symmetry == ref.symmetry and res.stability == ref.stability
    assert res.t_solve + res.t_eval + res.t_stability < res.elapsed


def test_a_finished_run_is_not_folded_again(uninterrupted, monkeypatch):
    import sys

    import sim.simulate  # noqa: F401

    files, ck = _store()
    first = simulate(PATTERN, checkpoint=ck, **KW)
    assert len(files) == 1 and np.array_equal(first.x, uninterrupted.x)
    module = sys.modules["sim.simulate"]
    calls = []
    monkeypatch.setattr(module, "_solve_stage", lambda *a, **k: calls.append(1))
    again = simulate(PATTERN, checkpoint=ck, **KW)
    assert calls == [] and again.resumed["stages_done"] == 10
    assert np.array_equal(again.x, first.x) and again.energy == first.energy
    assert again.stability == first.stability and again.newton_iterations == first.newton_iterations


def test_a_checkpoint_of_other_arguments_or_damaged_is_ignored(monkeypatch):
    p = Pattern(N=3, l=12.0, w=10.0, t=0.3)
    files, ck = _store()
    ref = simulate(p, h_mm=5.0, half=True, checkpoint=ck)
    (name,) = files
    other = simulate(p, h_mm=5.0, half=True, seed=1, checkpoint=ck)  # another imperfection: another run
    assert other.resumed is None and len(files) == 2
    files[name] = files[name][: len(files[name]) // 2]  # truncated
    res = simulate(p, h_mm=5.0, half=True, checkpoint=ck)
    assert res.resumed is None and np.array_equal(res.x, ref.x)


def test_pack_round_trip_and_keys():
    x = np.random.default_rng(0).normal(size=(5, 3))
    meta = {"done_stages": 2, "counted": None, "t": 0.1 + 0.2, "nan": float("nan")}
    key = run_key(Pattern(N=3, l=12.0, w=10.0), 1.5, None, np.arange(3.0))
    y, m = unpack(pack(key, x, meta), key)
    assert np.array_equal(x, y) and m["t"] == 0.1 + 0.2 and m["counted"] is None and np.isnan(m["nan"])
    assert unpack(pack(key, x, meta), run_key(Pattern(N=3, l=12.0, w=10.0), 1.5, None, np.arange(3.0) + 1)) is None
    assert run_key(Pattern(N=3, l=12.0, w=10.0)) != run_key(Pattern(N=3, l=12.0, w=10.0 + 1e-12))
    assert unpack(None, key) is None and unpack(b"not a checkpoint", key) is None


def test_folder_checkpoint_writes_files(tmp_path):
    ck = Checkpoint.in_folder(tmp_path / "ck")
    assert ck.load("a.npz") is None
    ck.save("a.npz", b"123")
    assert ck.load("a.npz") == b"123" and [p.name for p in (tmp_path / "ck").iterdir()] == ["a.npz"]
