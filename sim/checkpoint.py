"""Stage checkpoints: a folding stopped part way resumes from its last finished stage.

:func:`sim.simulate.simulate` with ``checkpoint=`` saves, after every folding stage it
finishes, the state and the run's bookkeeping (stage reached, iterations, times, escapes, the
symmetry and stability records, whether the half model was left for the full one) under a
name derived from every argument that shapes the folding path (:func:`run_key`).  A later
call with the same arguments finds it and folds on from there; the stages it skips are the
ones already done, so the equilibrium reached is the uninterrupted run's
(``tests/sim/test_checkpoint.py`` checks it bit for bit, with QDLDL and PARDISO: PARDISO's
analysis - its scaling and matching depend on the matrix's values - is replayed on the very
matrix the stopped run had analysed, which the checkpoint keeps).  The key includes a
fingerprint of the code (:func:`code_fingerprint`): a checkpoint of other code is ignored.
``simulate-accordion --out DIR`` keeps its checkpoints in DIR until the command has written
its results, so a run stopped by ``--timeout``, SIGTERM or SIGKILL resumes when the same
command is run again.

Work done after the last finished stage is lost (a stage is the unit); a timeout, which
stops inside a stage, saves nothing for that stage.
"""

from __future__ import annotations

import hashlib
import io
import json
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from accordion.provenance import source_fingerprint

__all__ = ["Checkpoint", "code_fingerprint", "pack", "unpack", "run_key"]

#: bump when the snapshot's content changes meaning: older files are then ignored
FORMAT = 1


@dataclass(frozen=True)
class Checkpoint:
    """Where checkpoints are read and written.

    Attributes
    ----------
    load : callable
        ``load(name) -> bytes or None`` (None: no such checkpoint).
    save : callable
        ``save(name, data)``, atomically (a reader must never see half a file).
    """

    load: Callable[[str], bytes | None]
    save: Callable[[str, bytes], None]

    @classmethod
    def in_folder(cls, folder) -> Checkpoint:
        """Checkpoints as files in ``folder`` (created on the first save)."""
        from accordion.results import atomic_write_bytes

        root = Path(folder)

        def load(name: str) -> bytes | None:
            try:
                return (root / name).read_bytes()
            except OSError:
                return None

        def save(name: str, data: bytes) -> None:
            root.mkdir(parents=True, exist_ok=True)
            atomic_write_bytes(root / name, data)

        return cls(load, save)


def run_key(*parts) -> str:
    """SHA-256 (hex) of the repr of ``parts``: numbers, strings, tuples, dataclasses (a
    frozen dataclass's repr gives every field, floats to the last digit) and ndarrays (their
    dtype, shape and bytes)."""
    h = hashlib.sha256(f"creaselab-sim-checkpoint-{FORMAT}".encode())
    for part in parts:
        if isinstance(part, np.ndarray):
            h.update(f"{part.dtype}{part.shape}".encode())
            h.update(np.ascontiguousarray(part).tobytes())
        else:
            h.update(repr(part).encode())
        h.update(b"\x00")
    return h.hexdigest()


def code_fingerprint() -> str:
    """SHA-256 of the source of the packages a folding runs (sim, accordion;
    :func:`accordion.provenance.source_fingerprint`): a checkpoint written by other code is
    not resumed (its tolerances, caps or escapes could differ)."""
    return source_fingerprint("sim", "accordion")


def pack(key: str, x: np.ndarray, meta: dict, arrays: dict | None = None) -> bytes:
    """A snapshot as bytes (NumPy .npz: the state ``x``, further ``arrays`` and ``meta`` as
    JSON; no pickles)."""
    buf = io.BytesIO()
    extra = {f"a_{k}": np.asarray(v) for k, v in (arrays or {}).items()}
    np.savez(buf, x=np.asarray(x, float), meta=np.array(json.dumps({"key": key, "format": FORMAT, **meta})), **extra)
    return buf.getvalue()


def unpack(data: bytes | None, key: str) -> tuple[np.ndarray, dict, dict] | None:
    """(x, meta, arrays) of a snapshot made with ``key``; None when ``data`` is None,
    unreadable, of another format or of another run."""
    if not data:
        return None
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            x = np.array(z["x"], float)
            arrays = {k[2:]: np.array(z[k]) for k in z.files if k.startswith("a_")}
    except (OSError, ValueError, KeyError, TypeError, EOFError, zipfile.BadZipFile):
        return None
    if not isinstance(meta, dict) or meta.get("key") != key or meta.get("format") != FORMAT:
        return None
    return x, meta, arrays
