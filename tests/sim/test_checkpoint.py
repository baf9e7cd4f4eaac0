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
    # every argument that shapes the path is in the key
    for kw in ({"max_iter": 400}, {"n_steps": 4}, {"imperfection": 2e-3}, {"mirror_check": False}):
        n = len(files)
        assert simulate(p, h_mm=5.0, half=True, checkpoint=ck, **kw).resumed is None and len(files) == n + 1
    files[name] = files[name][: len(files[name]) // 2]  # truncated
    res = simulate(p, h_mm=5.0, half=True, checkpoint=ck)
    assert res.resumed is None and np.array_equal(res.x, ref.x)
    # a readable snapshot whose content does not fit: ignored, the run folds from the start
    import sim.checkpoint as ckm

    ckm_key = ckm.unpack(files[name], None)  # (wrong key: None)
    assert ckm_key is None
    x, meta, arrays = ckm.unpack(ck.load(name), _key_of(files, name))
    files[name] = ckm.pack(meta["key"], x[:-1], meta, arrays)  # one node short
    res = simulate(p, h_mm=5.0, half=True, checkpoint=ck)
    assert res.resumed is None and np.array_equal(res.x, ref.x)


def _key_of(files, name):
    import io
    import json

    with np.load(io.BytesIO(files[name])) as z:
        return json.loads(str(z["meta"]))["key"]


def test_pardiso_resumes_to_the_same_bits(uninterrupted):
    """PARDISO's analysis (scaling, weighted matching) depends on the values of the matrix it
    analyses; a resumed run replays it on the matrix the stopped run had analysed, which the
    checkpoint keeps (without: states 8e-13 apart and 288 against 287 iterations, measured
    2026-12-14)."""
    pytest.importorskip("pypardiso")
    ref = simulate(PATTERN, linear_solver="pardiso", **KW)
    assert ref.linear_solver == "pardiso"
    for stop_after in (3, 7):
        files, ck = _store(stop_after)
        with pytest.raises(Stop):
            simulate(PATTERN, checkpoint=ck, linear_solver="pardiso", **KW)
        files2, _ = _store()
        files2.update(files)
        res = simulate(PATTERN, checkpoint=Checkpoint(files2.get, files2.__setitem__), linear_solver="pardiso", **KW)
        assert res.resumed["stages_done"] == stop_after
        assert np.array_equal(res.x, ref.x) and res.newton_iterations == ref.newton_iterations


def test_a_push_the_deadline_stops_leaves_the_stage_unfinished(monkeypatch):
    """A push off a saddle (or the mirror check's) that the deadline stops: the stage is not
    finished - no checkpoint, no success (before 2026-12-14 the stage counted as finished with
    the saddle left, and a resumed run went on from a state the uninterrupted one never had)."""
    import sys

    import sim.simulate  # noqa: F401

    module = sys.modules["sim.simulate"]
    push = module._push_both_ways
    pushes = []

    def late(model, x, v, hmin, stage, gtol, max_iter, max_step, deadline, solver):
        pushes.append(stage)
        return push(model, x, v, hmin, stage, gtol, max_iter, max_step, 0.0, solver)  # the deadline has passed

    monkeypatch.setattr(module, "_push_both_ways", late)
    files, ck = _store()
    saves = []
    res = simulate(PATTERN, checkpoint=Checkpoint(files.get, lambda n, d: (saves.append(n), files.update({n: d}))),
                   **KW)
    assert pushes and not res.success and "timeout" in res.message
    first = pushes[0]
    finished = [s for s in res.stages if s["success"]]
    assert len(saves) == len(finished) and res.stages[-1]["success"] is False
    assert (res.stages[-1]["s_central"], res.stages[-1]["s_transverse"]) == tuple(first)


def test_the_fallback_from_a_start_saves_its_stages(monkeypatch):
    """Newton failing from a start state folds from flat; that folding saves its stages too
    (before 2026-12-14, fifteenth session, with mirror_check=False it ran as a hand-made
    model, without checkpoints), and its stage records follow the failed attempt's."""
    import sys

    import sim.simulate  # noqa: F401

    module = sys.modules["sim.simulate"]
    p = Pattern(N=3, l=12.0, w=10.0, t=0.3)
    start = simulate(p, h_mm=5.0, half=True, mirror_check=False)
    solve = module._solve_stage
    calls = []

    def first_fails(*a, **k):
        calls.append(1)
        r = solve(*a, **k)
        return r if len(calls) > 1 else r.__class__(r.x, False, "not converged (forced)", r.nit, r.residual_norm,
                                                       r.energy)

    monkeypatch.setattr(module, "_solve_stage", first_fails)
    files, ck = _store()
    res = simulate(p, h_mm=4.0, half=True, mirror_check=False, start=start, checkpoint=ck)
    assert res.success and res.start["fallback"] is True
    (name,) = files  # the fallback's (the sequenced attempt finished no stage)
    assert unpack(files[name], _key_of(files, name))[1]["done_stages"] == 10
    assert res.stages[0]["success"] is False and len(res.stages) == 11
    assert res.newton_iterations == sum(s["nit"] for s in res.stages)


def test_pack_round_trip_and_keys():
    x = np.random.default_rng(0).normal(size=(5, 3))
    meta = {"done_stages": 2, "counted": None, "t": 0.1 + 0.2, "nan": float("nan")}
    key = run_key(Pattern(N=3, l=12.0, w=10.0), 1.5, None, np.arange(3.0))
    y, m, arrays = unpack(pack(key, x, meta, {"a": np.arange(4, dtype=np.int32)}), key)
    assert np.array_equal(x, y) and m["t"] == 0.1 + 0.2 and m["counted"] is None and np.isnan(m["nan"])
    assert arrays["a"].dtype == np.int32 and np.array_equal(arrays["a"], np.arange(4))
    assert unpack(pack(key, x, meta), run_key(Pattern(N=3, l=12.0, w=10.0), 1.5, None, np.arange(3.0) + 1)) is None
    assert run_key(Pattern(N=3, l=12.0, w=10.0)) != run_key(Pattern(N=3, l=12.0, w=10.0 + 1e-12))
    assert unpack(None, key) is None and unpack(b"not a checkpoint", key) is None


def test_folder_checkpoint_writes_files(tmp_path):
    ck = Checkpoint.in_folder(tmp_path / "ck")
    assert ck.load("a.npz") is None
    ck.save("a.npz", b"123")
    assert ck.load("a.npz") == b"123" and [p.name for p in (tmp_path / "ck").iterdir()] == ["a.npz"]
