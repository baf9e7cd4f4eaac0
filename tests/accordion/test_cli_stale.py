"""OutputDir removes only the temporary files creaselab itself leaves behind when killed."""

from __future__ import annotations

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
