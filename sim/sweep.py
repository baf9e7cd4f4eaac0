"""Parameter sweeps stored in SQLite: resumable, crash-safe, local or Dask-parallel.

One record per parameter set, keyed by the SHA-256 of its canonical JSON, so a rerun
skips what is done and a killed sweep loses only the runs in flight.  Each record is
written in its own transaction by the single coordinating process (workers only
compute), so SQLite is never written concurrently.  ``run_one`` is a pure function
of the parameters (the simulation is seeded), so the local pool and a Dask cluster
give identical records.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import logging
import sqlite3
import time
from collections.abc import Callable, Iterable
from pathlib import Path

from accordion.provenance import code_version, software

__all__ = ["canonical", "param_key", "expand_grid", "open_db", "done_keys", "run_one", "run_sweep", "records",
           "store", "PARAM_DEFAULTS"]

log = logging.getLogger("creaselab.sweep")

#: Every parameter of a run, with its default (interface units: mm, deg, GPa).
PARAM_DEFAULTS = {"N": None, "l_mm": None, "w_mm": None, "t_mm": 0.1, "E_GPa": 4.0, "nu": 0.4,
                  "psi0_deg": 90.0, "resolution": "coarse", "holes": False, "h_mm": None, "seed": 0}
#: parameters added after records were made: at these values they are left out of the key, so
#: those records keep theirs (the seed of the imperfection, 2026-12-14: docs/figures/sweep.sqlite)
KEY_NEUTRAL = {"seed": 0}

SCHEMA = """
CREATE TABLE IF NOT EXISTS runs (
    key TEXT PRIMARY KEY,
    params TEXT NOT NULL,
    status TEXT NOT NULL,
    message TEXT,
    result TEXT,
    elapsed_s REAL,
    code_version TEXT,
    created_utc TEXT
);
"""


def canonical(params: dict) -> dict:
    """Complete a parameter set with the defaults and normalise its types.

    Raises
    ------
    ValueError
        Unknown keys or missing N, l_mm, w_mm.
    """
    unknown = set(params) - set(PARAM_DEFAULTS)
    if unknown:
        raise ValueError(f"unknown sweep parameters {sorted(unknown)}; known: {sorted(PARAM_DEFAULTS)}")
    p = {**PARAM_DEFAULTS, **params}
    for k in ("N", "l_mm", "w_mm"):
        if p[k] is None:
            raise ValueError(f"every run needs {k}")
    out = {}
    for k, v in p.items():
        if k == "N":
            out[k] = int(v)
        elif k == "resolution":
            out[k] = str(v)
        elif k == "holes":
            out[k] = v if isinstance(v, bool) else str(v).lower() in ("1", "true", "yes")
        elif k == "seed":
            out[k] = int(v)
        elif k == "h_mm":  # an element size replaces the named resolution (as simulate-accordion --h-mm)
            out[k] = None if v is None or str(v).lower() in ("", "none") else float(v)
        else:
            out[k] = float(v)
    return out


def param_key(params: dict) -> str:
    """SHA-256 of the canonical parameters (sorted JSON), without those at their
    :data:`KEY_NEUTRAL` value."""
    p = {k: v for k, v in canonical(params).items() if k not in KEY_NEUTRAL or v != KEY_NEUTRAL[k]}
    return hashlib.sha256(json.dumps(p, sort_keys=True).encode()).hexdigest()


def expand_grid(spec: str) -> list[dict]:
    """``"N=7,13;l_mm=20,40;w_mm=14.3"`` -> the Cartesian product as parameter dicts."""
    axes = []
    for part in filter(None, (s.strip() for s in spec.split(";"))):
        if "=" not in part:
            raise ValueError(f"grid axis {part!r} must look like name=v1,v2,...")
        name, vals = part.split("=", 1)
        values = [v.strip() for v in vals.split(",") if v.strip()]
        if not values:
            raise ValueError(f"grid axis {name!r} has no values")
        axes.append((name.strip(), values))
    names = [a for a, _ in axes]
    return [canonical(dict(zip(names, combo, strict=True))) for combo in itertools.product(*[v for _, v in axes])]


def open_db(path: Path) -> sqlite3.Connection:
    """Open (or create) a sweep database; WAL journal for crash safety."""
    con = sqlite3.connect(str(path), timeout=30)
    con.execute("PRAGMA journal_mode=WAL")
    con.execute("PRAGMA synchronous=FULL")
    con.executescript(SCHEMA)
    return con


def done_keys(con: sqlite3.Connection) -> set[str]:
    """Keys already recorded (successful or failed: a failure is a result too)."""
    return {r[0] for r in con.execute("SELECT key FROM runs")}


def run_one(params: dict, timeout: float | None = None) -> dict:
    """Simulate one parameter set; returns a record (never raises for a failed run)."""
    from accordion.pattern import Pattern

    from .cli import summarize
    from .simulate import simulate

    p = canonical(params)
    t0 = time.perf_counter()
    try:
        pattern = Pattern.from_mm_deg(p["N"], p["l_mm"], p["w_mm"], p["t_mm"], p["E_GPa"], p["nu"], p["psi0_deg"])
    except ValueError as exc:
        return {"key": param_key(p), "params": p, "status": "invalid", "message": str(exc), "result": None,
                "elapsed_s": 0.0}
    kw = {"timeout": timeout, "seed": p["seed"]}
    if p["h_mm"] is not None:
        kw["h_mm"] = p["h_mm"]
    if p["holes"]:
        kw["holes"] = True
    try:
        res = simulate(pattern, p["resolution"], **kw)
    except (ValueError, ArithmeticError, MemoryError) as exc:
        return {"key": param_key(p), "params": p, "status": "failed", "message": f"{type(exc).__name__}: {exc}",
                "result": None, "elapsed_s": time.perf_counter() - t0}
    if not res.success:
        return {"key": param_key(p), "params": p, "status": "failed", "message": res.message, "result": None,
                "elapsed_s": time.perf_counter() - t0}
    summary = summarize(res, p["resolution"] if p["h_mm"] is None else "h_mm", "sweep", p["h_mm"])
    summary.pop("crease_points", None)  # large; the shape can be recomputed from the parameters
    summary.pop("elapsed_s", None)
    summary["software"] = software()  # which libraries made it (the code_version column: which code)
    return {"key": param_key(p), "params": p, "status": "ok", "message": "converged", "result": summary,
            "elapsed_s": time.perf_counter() - t0}


def _store(con: sqlite3.Connection, rec: dict, version: str) -> bool:
    with con:  # one transaction per record
        cur = con.execute(
            "INSERT OR IGNORE INTO runs (key, params, status, message, result, elapsed_s, code_version, created_utc)"
            " VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
            (rec["key"], json.dumps(rec["params"], sort_keys=True), rec["status"], rec["message"],
             None if rec["result"] is None else json.dumps(_clean(rec["result"]), sort_keys=True),
             rec["elapsed_s"], version, time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())))
    return cur.rowcount == 1


def store(con: sqlite3.Connection, rec: dict) -> bool:
    """Store one record of :func:`run_one` (its own transaction); False if its key was there."""
    return _store(con, rec, code_version())


def _clean(obj):
    from accordion.results import to_jsonable

    return to_jsonable(obj)


def run_sweep(
    con: sqlite3.Connection,
    param_sets: Iterable[dict],
    *,
    workers: int = 1,
    dask_address: str | None = None,
    timeout: float | None = None,
    progress: Callable[[int, int, dict], None] | None = None,
    runner: Callable[..., dict] = run_one,
) -> dict:
    """Run every parameter set not yet in the database.

    Parameters
    ----------
    con : sqlite3.Connection
    param_sets : iterable of dict
    workers : int
        Local processes (1: in this process).
    dask_address : str, optional
        Scheduler address of an existing Dask distributed cluster (e.g. ``tcp://host:8786``).
    timeout : float, optional
        Wall-clock seconds per run.
    progress : callable, optional
        ``progress(done, total, record)`` after each stored record.

    Returns
    -------
    dict
        ``total``, ``skipped`` (already done), ``ran``, ``ok``, ``failed``.
    """
    todo, seen = [], set()
    have = done_keys(con)
    all_sets = [canonical(p) for p in param_sets]
    for p in all_sets:
        k = param_key(p)
        if k in have or k in seen:
            continue
        seen.add(k)
        todo.append(p)
    version = code_version()
    stats = {"total": len(all_sets), "skipped": len(all_sets) - len(todo), "ran": 0, "ok": 0, "failed": 0}

    def take(rec):
        if _store(con, rec, version):
            stats["ran"] += 1
            stats["ok" if rec["status"] == "ok" else "failed"] += 1
        if progress is not None:
            progress(stats["ran"] + stats["skipped"], stats["total"], rec)

    if dask_address:
        from distributed import Client, as_completed

        with Client(dask_address, timeout="30s") as client:
            futs = client.map(runner, todo, timeout=timeout, pure=False)
            for fut in as_completed(futs):
                take(fut.result())
    elif workers > 1 and len(todo) > 1:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor, as_completed

        # forkserver, not fork: the simulator's numba kernels run on OpenMP threads, and
        # GNU OpenMP terminates a child forked from a process that used it
        ctx = multiprocessing.get_context("forkserver")
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_one_thread) as ex:
            futs = [ex.submit(runner, p, timeout) for p in todo]
            for fut in as_completed(futs):
                take(fut.result())
    else:
        for p in todo:
            take(runner(p, timeout))
    return stats


def _one_thread():
    """Worker initialiser: one numba thread and one PARDISO thread per worker process (the
    workers fill the cores).  PARDISO's CNR mode keeps the bits of a two-thread run, so a
    sweep's states are those of single runs.  With PARDISO on two threads in each of two
    workers the medium grid of benchmarks/sweep_throughput.py took 45.1 s against 32.7 s with
    one worker (2026-12-13)."""
    import numba

    from .newton import PardisoSolver

    numba.set_num_threads(1)
    PardisoSolver.THREADS = 1


def records(con: sqlite3.Connection, status: str | None = "ok") -> list[dict]:
    """All records (optionally of one status) as dicts with parsed params/result; a record
    made before a :data:`KEY_NEUTRAL` parameter existed reads as having its neutral value
    (it was run with it)."""
    q = "SELECT key, params, status, message, result, elapsed_s, code_version FROM runs"
    rows = con.execute(q + (" WHERE status = ?" if status else ""), (status,) if status else ()).fetchall()
    out = []
    for key, params, st, msg, result, el, ver in rows:
        out.append({"key": key, "params": {**KEY_NEUTRAL, **json.loads(params)}, "status": st, "message": msg,
                    "result": None if result is None else json.loads(result), "elapsed_s": el,
                    "code_version": ver})
    return out


