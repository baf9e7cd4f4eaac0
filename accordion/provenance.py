"""What produced a result: creaselab's version, revision and sources, and the numerical
libraries it ran on.

A folding's load path depends on rounding (docs/sim.md, "path dependence"): on 2026-12-14 the
same commit took 1771 Newton iterations on the coarse N=13 l=60 w=14.3 seed 1 in one virtual
environment and 1229 in a fresh one with newer numpy and scipy.  So every command's JSON says
which code and which libraries made it (:func:`software`, the ``software`` key), and a
checkpoint is resumed only by the same sources (:func:`source_fingerprint`).
"""

from __future__ import annotations

import copy
import functools
import hashlib
import importlib.metadata
import os
import platform
import subprocess
from pathlib import Path

__all__ = ["PACKAGES", "SOURCES", "code_version", "software", "source_fingerprint"]

#: the creaselab packages, by their folder next to this one
SOURCES = ("accordion", "photo", "scan", "sim", "compare")
#: the distributions whose versions a result records: the arithmetic (numpy, scipy, numba and
#: its LLVM, the sparse solvers, MKL) and the readers and geometry libraries
PACKAGES = ("numpy", "scipy", "numba", "llvmlite", "qdldl", "pypardiso", "mkl", "cvxopt", "open3d",
            "opencv-python-headless", "scikit-image", "pillow", "trimesh", "matplotlib")
#: a file of creaselab's that a git checkout of creaselab tracks (is this checkout ours?)
_MARKER = "accordion/provenance.py"

_ROOT = Path(__file__).resolve().parent.parent


@functools.cache
def source_fingerprint(*packages: str) -> str:
    """SHA-256 (hex) of the ``*.py`` files of creaselab's ``packages`` (default: all of
    :data:`SOURCES`), each file's name and bytes in sorted order, package by package; a
    package folder that is missing adds nothing, nor do hidden names and non-files."""
    h = hashlib.sha256()
    for pkg in packages or SOURCES:
        for f in sorted((_ROOT / pkg).glob("*.py")):
            # not an editor's lock or backup (.#cli.py, a dangling link) nor anything but a file
            if f.name.startswith(".") or not f.is_file():
                continue
            h.update(f.name.encode())
            h.update(f.read_bytes())
    return h.hexdigest()


@functools.cache
def code_version() -> str:
    """``version+rev``: the short git revision of the checkout creaselab's sources are
    tracked in (creaselab may be a folder of a larger repository), with ``-dirty`` when
    those sources (:data:`SOURCES`, pyproject.toml) differ from it, untracked modules
    included; the version alone when they are not tracked by git (an installed copy, a
    folder inside another project's repository) or git cannot tell."""
    from accordion import __version__

    def git(*args):
        return subprocess.run(["git", *args], capture_output=True, text=True, cwd=_ROOT,
                              timeout=5)

    try:
        if git("ls-files", "--error-unmatch", _MARKER).returncode:
            return __version__
        rev = git("rev-parse", "--short", "HEAD").stdout.strip()
        dirty = git("status", "--porcelain", "--", *SOURCES, "pyproject.toml").stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return __version__
    return f"{__version__}+{rev}{'-dirty' if dirty else ''}" if rev else __version__


def _version(name: str) -> str | None:
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return None


def software() -> dict:
    """The ``software`` record of a result (a fresh copy each call): ``creaselab``
    (:func:`code_version`), ``sources_sha256`` (:func:`source_fingerprint` of every package,
    16 hex digits), ``python``, ``machine`` (OS and processor), ``cpus`` and ``packages``
    (each of :data:`PACKAGES`: its installed version, None when absent).  A field that
    cannot be read is None: a result is never lost to its provenance."""
    return copy.deepcopy(_software())


@functools.cache
def _software() -> dict:
    def safe(f):
        try:
            return f()
        except Exception:  # noqa: BLE001 - provenance must not fail a finished command
            return None

    return {
        "creaselab": safe(code_version),
        "sources_sha256": safe(lambda: source_fingerprint()[:16]),
        "python": platform.python_version(),
        "machine": f"{platform.system()} {platform.machine()}",
        "cpus": os.cpu_count(),
        "packages": {name: safe(lambda name=name: _version(name)) for name in PACKAGES},
    }
