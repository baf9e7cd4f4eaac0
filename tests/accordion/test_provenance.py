"""accordion.provenance: what a result records of the code and libraries that made it."""

import importlib
import platform
import shutil
import subprocess

import numpy as np
import pytest
import scipy

import accordion
from accordion.cli import stamp

prov = importlib.import_module("accordion.provenance")


@pytest.fixture
def tree(tmp_path, monkeypatch):
    """A stand-in for creaselab's folder: two packages, the caches cleared around the test."""
    for pkg, files in {"a": {"x.py": "A = 1\n", "y.py": "B = 2\n"}, "b": {"z.py": "C = 3\n"}}.items():
        (tmp_path / pkg).mkdir()
        for name, text in files.items():
            (tmp_path / pkg / name).write_text(text)
    monkeypatch.setattr(prov, "_ROOT", tmp_path)
    prov.source_fingerprint.cache_clear()
    prov.code_version.cache_clear()
    yield tmp_path
    prov.source_fingerprint.cache_clear()
    prov.code_version.cache_clear()


def test_software_records_the_installed_versions():
    s = prov.software()
    assert s["packages"]["numpy"] == np.__version__ and s["packages"]["scipy"] == scipy.__version__
    assert set(s["packages"]) == set(prov.PACKAGES)
    assert s["python"] == platform.python_version()
    assert s["creaselab"].startswith(accordion.__version__)
    assert len(s["sources_sha256"]) == 16 and int(s["sources_sha256"], 16) >= 0
    assert prov._version("no-such-distribution-creaselab") is None


def test_the_source_fingerprint_follows_every_byte_and_name(tree):
    first = prov.source_fingerprint("a", "b")
    prov.source_fingerprint.cache_clear()
    assert prov.source_fingerprint("a", "b") == first  # deterministic
    assert prov.source_fingerprint("a", "b", "missing") == first  # a missing package adds nothing
    assert prov.source_fingerprint("b", "a") != first  # the packages' order is part of it
    (tree / "a" / "y.py").write_text("B = 3\n")
    prov.source_fingerprint.cache_clear()
    changed = prov.source_fingerprint("a", "b")
    (tree / "a" / "y.py").write_text("B = 2\n")
    (tree / "a" / "y.py").rename(tree / "a" / "w.py")
    prov.source_fingerprint.cache_clear()
    renamed = prov.source_fingerprint("a", "b")
    assert len({first, changed, renamed}) == 3


@pytest.mark.skipif(shutil.which("git") is None, reason="git is not installed")
def test_the_code_version_names_the_revision_and_a_dirty_tree(tree, monkeypatch):
    assert prov.code_version() == accordion.__version__  # not a checkout
    prov.code_version.cache_clear()

    def git(*args):
        subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", *args], cwd=tree, check=True,
                       capture_output=True)

    git("init", "-q")
    git("add", ".")
    git("commit", "-q", "-m", "x")
    rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=tree, capture_output=True,
                         text=True).stdout.strip()
    assert prov.code_version() == f"{accordion.__version__}+{rev}"
    (tree / "b" / "z.py").write_text("C = 4\n")
    prov.code_version.cache_clear()
    assert prov.code_version() == f"{accordion.__version__}+{rev}-dirty"
    # a checkout above creaselab's folder is another project's: its revision is not ours
    monkeypatch.setattr(prov, "_ROOT", tree / "a")
    prov.code_version.cache_clear()
    assert prov.code_version() == accordion.__version__


def test_stamp_adds_elapsed_and_software_but_keeps_what_the_handler_set():
    d = stamp({"elapsed_s": 1.5}, 0.0)
    assert d["elapsed_s"] == 1.5 and d["software"] == prov.software()
    assert stamp({"software": "mine"}, 0.0)["software"] == "mine"
