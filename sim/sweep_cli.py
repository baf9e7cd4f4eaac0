"""``sweep-accordion``: run a grid or a list of simulations into a SQLite database.

    sweep-accordion --grid "N=9,13;l_mm=20,40,80;w_mm=14.3" --db sweep.sqlite --workers 2
    sweep-accordion --list runs.csv --db sweep.sqlite --dask tcp://scheduler:8786

A rerun skips the parameter sets already recorded; killing it loses only the runs in
flight.  Progress on stderr.
"""

from __future__ import annotations

import argparse
import csv
import logging
import sys
from pathlib import Path

from accordion.cli import InputError, make_parser, positive_float, positive_int, run

__all__ = ["main"]

log = logging.getLogger("creaselab.sweep")


def _parser() -> argparse.ArgumentParser:
    p = make_parser("sweep-accordion", "Run many simulations into a resumable SQLite database.")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--grid", help='axes "name=v1,v2;name=..." over N, l_mm, w_mm, t_mm, E_GPa, nu, psi0_deg, '
                     "resolution, holes, h_mm, seed (of the imperfection: seed=0,1,2,3,4 measures how much R "
                     "depends on the folding path)")
    src.add_argument("--list", type=Path, help="CSV with one run per row (same column names)")
    p.add_argument("--db", type=Path, default=Path("sweep.sqlite"), help="SQLite database (sweep.sqlite)")
    p.add_argument("--resolution", choices=["coarse", "medium", "fine"], default=None,
                   help="resolution of runs that do not give one (default coarse)")
    p.add_argument("--workers", type=positive_int, default=1, help="local processes (1)")
    p.add_argument("--dask", metavar="ADDRESS", help="address of an existing Dask distributed scheduler")
    p.add_argument("--timeout", type=positive_float, default=None, help="seconds per run")
    return p


def _param_sets(args) -> list[dict]:
    from .sweep import canonical, expand_grid

    try:
        if args.grid:
            sets = expand_grid(args.grid)
        else:
            with open(args.list, newline="") as fh:
                rows = [{k: v for k, v in r.items() if v not in (None, "")} for r in csv.DictReader(fh)]
            sets = [canonical(r) for r in rows]
    except (OSError, ValueError, TypeError) as exc:
        raise InputError(f"bad sweep definition: {exc}") from None
    if args.resolution:  # the default of runs that name none (grids without a resolution axis)
        named = args.grid and "resolution=" in args.grid
        sets = [s if named else canonical({**s, "resolution": args.resolution}) for s in sets]
    if not sets:
        raise InputError("the sweep is empty")
    return sets


def _handler(args, out) -> dict:
    from .sweep import open_db, run_sweep

    sets = _param_sets(args)
    try:
        con = open_db(args.db)
    except Exception as exc:  # noqa: BLE001 - sqlite3 errors of many kinds
        raise InputError(f"cannot open the database {args.db}: {exc}") from None
    bar = None
    if sys.stderr.isatty() and not args.quiet:
        from tqdm import tqdm

        bar = tqdm(total=len(sets), file=sys.stderr, unit="run")

    def progress(done, total, rec):
        if bar is not None:
            bar.n = done
            bar.refresh()
        else:
            shown = {k: rec["params"][k] for k in ("N", "l_mm", "w_mm", "psi0_deg")}
            if rec["params"].get("seed"):  # runs that differ only by the imperfection's seed apart
                shown["seed"] = rec["params"]["seed"]
            log.info("[%d/%d] %s %s", done, total, rec["status"], shown)

    try:
        stats = run_sweep(con, sets, workers=args.workers, dask_address=args.dask, timeout=args.timeout,
                          progress=progress)
    except OSError as exc:
        raise InputError(f"cannot reach the Dask scheduler {args.dask}: {exc}") from None
    finally:
        if bar is not None:
            bar.close()
        con.close()
    stats["db"] = str(args.db)
    return stats


def main(argv=None) -> int:
    """Entry point of ``sweep-accordion``."""
    return run(_parser(), _handler, argv, inputs=lambda a: [a.list] if a.list else [], resumable=True)


if __name__ == "__main__":
    raise SystemExit(main())
