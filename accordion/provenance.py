"""What produced a result: creaselab's version, revision and sources, and the numerical
libraries it ran on.

A folding's load path depends on rounding (docs/sim.md, "path dependence"): on 2026-12-14 the
same commit took 1771 Newton iterations on the coarse N=13 l=60 w=14.3 seed 1 in one virtual
environment and 1229 in a fresh one with newer numpy and scipy.  So every command's JSON says
which code and which libraries made it (:func:`software`, the ``software`` key), and a
checkpoint is resumed only by the same sources (:func:`source_fingerprint`).
"""

from __future__ import annotations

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
PACKAGES = ("numpy", "scipy", "numba", "llvmlite", "qdldl", "pypardiso", "mkl", "open3d",
            "opencv-python-headless", "scikit-image", "trimesh", "matplotlib")

_ROOT = Path(__file__).resolve().parent.parent


@functools.cache
def source_fingerprint(*packages: str) -> str:
    """SHA-256 (hex) of the ``*.py`` files of creaselab's ``packages`` (default: all of
    :data:`SOURCES`), each file's name and bytes in sorted order, package by package; a
    package folder that is missing adds nothing."""
    h = hashlib.sha256()
    for pkg in packages or SOURCES:
        for f in sorted((_ROOT / pkg).glob("*.py")):
            h.update(f.name.encode())
            h.update(f.read_bytes())
    return h.hexdigest()


@functools.cache
def code_version() -> str:
    """``version+rev`` (the short git revision of the checkout; ``-dirty`` when tracked files
    differ from it), or the version alone outside a git checkout."""
    from accordion import __version__

    def git(*args):
        return subprocess.run(["git", *args], capture_output=True, text=True, cwd=_ROOT,
                              timeout=5)

    try:
        top = git("rev-parse", "--show-toplevel")
        if top.returncode or Path(top.stdout.strip()).resolve() != _ROOT:
            return __version__  # installed outside a checkout (or inside another repository)
        rev = git("rev-parse", "--short", "HEAD").stdout.strip()
        dirty = git("status", "--porcelain", "--untracked-files=no").stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return __version__
    return f"{__version__}+{rev}{'-dirty' if dirty else ''}" if rev else __version__


def _version(name: str) -> str | None:
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return None


@functools.cache
def software() -> dict:
    """The ``software`` record of a result: ``creaselab`` (:func:`code_version`),
    ``sources_sha256`` (:func:`source_fingerprint` of every package, 16 hex digits),
    ``python``, ``machine`` (OS and processor), ``cpus`` and ``packages`` (each of
    :data:`PACKAGES`: its installed version, None when absent)."""
    return {
        "creaselab": code_version(),
        "sources_sha256": source_fingerprint()[:16],
        "python": platform.python_version(),
        "machine": f"{platform.system()} {platform.machine()}",
        "cpus": os.cpu_count(),
        "packages": {name: _version(name) for name in PACKAGES},
    }
