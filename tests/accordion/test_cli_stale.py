"""OutputDir removes only the temporary files creaselab itself leaves behind when killed."""

from __future__ import annotations

import os

import pytest

from accordion.cli import MANIFEST, OutputDir


def test_reopen_sweeps_own_stale_temporaries_only(tmp_path):
    out = OutputDir(tmp_path)
    out.write_json("a_result.json", {"x": 1})
    out.write_text("b.txt", "b")
    own = [".a_result.json.ab12_xYz.tmp", f".{MANIFEST}.q1w2e3r4.tmp", ".b.partial.txt"]
    foreign = [".user_notes.a1b2c3d4.tmp", ".zzz.partial.png", "keep.tmp", ".a_result.json.short.tmp"]
    for n in own + foreign:
        (tmp_path / n).write_text("half")
    OutputDir(tmp_path)
    left = {p.name for p in tmp_path.iterdir()}
    assert not left & set(own)
    assert set(foreign) <= left
    assert {"a_result.json", "b.txt", MANIFEST} <= left
    assert (tmp_path / "a_result.json").read_text().strip().startswith("{")


@pytest.mark.parametrize("method", ["write_bytes", "write_with"])
def test_a_run_stopped_right_after_the_rename_leaves_its_file_resumable(tmp_path, monkeypatch, method):
    """SIGTERM can arrive between a result's rename into place and the manifest's update
    (tests/robustness/test_faults.py hit it: the resumed batch then refused its own
    p0_result.json as "not written by creaselab").  The name is listed before the rename,
    so a run stopped just after it leaves a file the next run may overwrite."""
    import accordion.cli as cli

    real_replace, real_atomic = os.replace, cli.atomic_write_bytes

    def stop_after(*args):
        raise KeyboardInterrupt

    def atomic_then_stop(dest, data):
        real_atomic(dest, data)
        stop_after()

    def replace_then_stop(a, b):
        real_replace(a, b)
        if ".partial" in os.fspath(a):  # the result's rename, not the manifest's
            stop_after()

    out = cli.OutputDir(tmp_path / "out")
    if method == "write_bytes":
        monkeypatch.setattr(cli, "atomic_write_bytes", atomic_then_stop)
        with pytest.raises(KeyboardInterrupt):
            out.write_bytes("r.json", b"{}")
    else:
        monkeypatch.setattr(cli.os, "replace", replace_then_stop)
        with pytest.raises(KeyboardInterrupt):
            out.write_with("r.png", lambda p: p.write_bytes(b"png"))
    monkeypatch.undo()
    name = "r.json" if method == "write_bytes" else "r.png"
    assert (tmp_path / "out" / name).exists()
    again = cli.OutputDir(tmp_path / "out")
    assert again.path(name) == tmp_path / "out" / name  # owned: no "not written by creaselab"
