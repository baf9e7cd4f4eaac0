"""Result schema helpers: dataclasses and numpy values -> JSON, atomic file writes.

JSON rules (``shared/CONVENTIONS.md``): a key that cannot be computed is present with
the value ``null``; non-finite floats (nan, inf) are written as ``null``; arrays
become nested lists.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["to_jsonable", "dumps", "atomic_write_bytes", "atomic_write_text", "write_json"]


def to_jsonable(obj):
    """Convert a result to plain JSON types.

    Parameters
    ----------
    obj : dataclass, dict, list, tuple, numpy array or scalar, str, None

    Returns
    -------
    dict, list, float, int, str, bool or None
        nan and inf become None.
    """
    if obj is None or isinstance(obj, (str, bool)):
        return obj
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, Path):
        return str(obj)
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        if hasattr(obj, "to_dict"):
            return to_jsonable(obj.to_dict())
        return {f.name: to_jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    raise TypeError(f"cannot convert {type(obj).__name__} to JSON")


def dumps(obj, indent: int | None = 2) -> str:
    """JSON text of :func:`to_jsonable` (strict: no NaN tokens)."""
    return json.dumps(to_jsonable(obj), indent=indent, allow_nan=False)


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write a file atomically: a temporary file in the same folder, then rename.

    A reader never sees a half-written file and a crash leaves the old file intact.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        # mkstemp creates 0600 files; give the result the permissions of a normal file
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Atomic UTF-8 text write (see :func:`atomic_write_bytes`)."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def write_json(path: str | os.PathLike, obj) -> Path:
    """Write a result as indented JSON, atomically."""
    return atomic_write_text(path, dumps(obj) + "\n")
