"""accordion.provenance: what a result records of the code and libraries that made it."""

import importlib
import json
import platform
import shutil
import subprocess
import time

import numpy as np
import pytest
import scipy

import accordion
from accordion.cli import OutputDir, stamp

prov = importlib.import_module("accordion.provenance")
needs_git = pytest.mark.skipif(shutil.which("git") is None, reason="git is not installed")


def _clear():
    prov.source_fingerprint.cache_clear()
    prov.code_version.cache_clear()


@pytest.fixture
def tree(tmp_path, monkeypatch):
    """A stand-in for creaselab's folder (tmp/creaselab: two of its packages and a README),
    the caches cleared around the test."""
    root = tmp_path / "creaselab"
    files = {"accordion/provenance.py": "P = 0\n", "accordion/x.py": "A = 1\n", "accordion/y.py": "B = 2\n",
             "sim/z.py": "C = 3\n", "README.md": "read me\n"}
    for name, text in files.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text)
    monkeypatch.setattr(prov, "_ROOT", root)
    _clear()
    yield root
    _clear()


def _git(where, *args):
    return subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", *args], cwd=where, check=True,
                          capture_output=True, text=True).stdout.strip()


def test_software_records_the_installed_versions():
    s = prov.software()
    assert s["packages"]["numpy"] == np.__version__ and s["packages"]["scipy"] == scipy.__version__
    assert set(s["packages"]) == set(prov.PACKAGES)
    assert s["python"] == platform.python_version()
    assert s["creaselab"].startswith(accordion.__version__)
    assert len(s["sources_sha256"]) == 16 and int(s["sources_sha256"], 16) >= 0
    assert prov._version("no-such-distribution-creaselab") is None
    s["packages"]["numpy"] = "changed"  # a copy: what the next result records is untouched
    assert prov.software()["packages"]["numpy"] == np.__version__


def test_the_source_fingerprint_follows_every_byte_and_name(tree):
    first = prov.source_fingerprint("accordion", "sim")
    _clear()
    assert prov.source_fingerprint("accordion", "sim") == first  # deterministic
    assert prov.source_fingerprint("accordion", "sim", "missing") == first  # a missing package adds nothing
    assert prov.source_fingerprint("sim", "accordion") != first  # the packages' order is part of it
    # an editor's lock file (a dangling link) and a hidden backup are not sources
    (tree / "accordion" / ".#x.py").symlink_to(tree / "nowhere")
    (tree / "accordion" / ".y.py").write_text("junk\n")
    _clear()
    assert prov.source_fingerprint("accordion", "sim") == first
    (tree / "accordion" / "y.py").write_text("B = 3\n")
    _clear()
    changed = prov.source_fingerprint("accordion", "sim")
    (tree / "accordion" / "y.py").write_text("B = 2\n")
    (tree / "accordion" / "y.py").rename(tree / "accordion" / "w.py")
    _clear()
    renamed = prov.source_fingerprint("accordion", "sim")
    assert len({first, changed, renamed}) == 3


@needs_git
def test_the_code_version_names_the_revision_and_changed_sources(tree):
    v = accordion.__version__
    assert prov.code_version() == v  # not a checkout
    _git(tree, "init", "-q")
    _git(tree, "add", ".")
    _git(tree, "commit", "-q", "-m", "x")
    rev = _git(tree, "rev-parse", "--short", "HEAD")
    _clear()
    assert prov.code_version() == f"{v}+{rev}"
    (tree / "README.md").write_text("edited\n")  # not a source: still the commit's code
    _clear()
    assert prov.code_version() == f"{v}+{rev}"
    (tree / "sim" / "new.py").write_text("D = 4\n")  # an untracked module is code that runs
    _clear()
    assert prov.code_version() == f"{v}+{rev}-dirty"
    (tree / "sim" / "new.py").unlink()
    (tree / "sim" / "z.py").write_text("C = 4\n")
    _clear()
    assert prov.code_version() == f"{v}+{rev}-dirty"


@needs_git
def test_the_code_version_inside_other_repositories(tree):
    """creaselab as a tracked folder of a larger repository has that repository's revision;
    an untracked copy inside another project's repository has none."""
    outer = tree.parent
    _git(outer, "init", "-q")
    (outer / "other.txt").write_text("another project\n")
    _git(outer, "add", "other.txt")
    _git(outer, "commit", "-q", "-m", "other")
    assert prov.code_version() == accordion.__version__  # inside, but not tracked there
    _git(outer, "add", "creaselab")
    _git(outer, "commit", "-q", "-m", "with creaselab")
    _clear()
    assert prov.code_version() == f"{accordion.__version__}+{_git(outer, 'rev-parse', '--short', 'HEAD')}"


def test_stamp_and_write_json_add_the_record_without_changing_the_callers_object(tmp_path):
    t0 = time.perf_counter()
    d = stamp({}, t0)
    assert d["elapsed_s"] >= 0 and d["software"] == prov.software()
    assert stamp({"elapsed_s": 1.5, "software": "mine"}, t0) == {"elapsed_s": 1.5, "software": "mine"}
    out = OutputDir(tmp_path / "o")
    row = {"R_mm": 1.0}
    out.write_json("row.json", row)
    assert row == {"R_mm": 1.0}
    assert json.loads((tmp_path / "o" / "row.json").read_text()) == {"R_mm": 1.0, "software": prov.software()}
