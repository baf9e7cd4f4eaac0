"""``design-accordion --target-R-mm R``: pattern dimensions that produce a target R.

Given N, w (and optionally t, Psi0, a required regime), finds the face length l by
bracketing over sweep records (``--db``) and direct simulations, then reports the
proposal's R from a final simulation.  New simulations are added to the database.
"""

from __future__ import annotations

import argparse
import logging
import math
from pathlib import Path

import numpy as np

from accordion.cli import AnalysisError, InputError, make_parser, positive_float, positive_int, run

__all__ = ["main"]

log = logging.getLogger("creaselab.design")


def _parser() -> argparse.ArgumentParser:
    p = make_parser("design-accordion", "Find pattern dimensions whose simulated R hits a target.")
    p.add_argument("--target-R-mm", type=positive_float, required=True, help="target radius, mm")
    p.add_argument("--N", type=positive_int, required=True, help="number of transverse creases")
    p.add_argument("--w-mm", type=positive_float, required=True, help="face width w, mm")
    p.add_argument("--t-mm", type=positive_float, default=0.1, help="thickness, mm (0.1)")
    p.add_argument("--psi0-deg", type=positive_float, default=90.0, help="rest angle, deg (90)")
    p.add_argument("--regime", choices=["I", "II", "III"], help="required regime of the proposal")
    p.add_argument("--l-range", default=None, metavar="LO,HI", help="face lengths searched, mm (default 1w..15w)")
    p.add_argument("--resolution", choices=["coarse", "medium", "fine"], default="coarse")
    p.add_argument("--db", type=Path, default=None, help="sweep database to reuse and extend")
    return p


def _handler(args, out) -> dict:
    from .design import design_length
    from .sweep import canonical, open_db, param_key, records, run_one, run_sweep

    if args.psi0_deg > 180:
        raise InputError("--psi0-deg must be at most 180")
    try:
        lo, hi = ((float(v) for v in args.l_range.split(",")) if args.l_range else (args.w_mm, 15 * args.w_mm))
    except ValueError:
        raise InputError(f"--l-range must be LO,HI in mm, got {args.l_range!r}") from None
    if not (0 < lo < hi):
        raise InputError("--l-range needs 0 < LO < HI")
    base = {"N": args.N, "w_mm": args.w_mm, "t_mm": args.t_mm, "psi0_deg": args.psi0_deg,
            "resolution": args.resolution}
    con = open_db(args.db) if args.db else None
    known = {}
    if con is not None:
        for r in records(con):
            p = r["params"]
            if all(p.get(k) == canonical({**base, "l_mm": p["l_mm"]})[k] for k in base) and r["result"]:
                known[p["l_mm"]] = (r["result"].get("R_mm") or math.nan, r["result"].get("regime"))
        log.info("%d matching sweep records reused", len(known))

    def evaluate(l_mm):
        params = canonical({**base, "l_mm": l_mm})
        log.info("simulating l = %.3f mm", l_mm)
        if con is not None:
            run_sweep(con, [params])
            rec = [r for r in records(con, status=None) if r["key"] == param_key(params)][0]
        else:
            rec = run_one(params)
        res = rec["result"] or {}
        R = res.get("R_mm")
        return (math.nan if R is None else float(R)), res.get("regime")

    grid = np.geomspace(lo, hi, 7)
    d = design_length(evaluate, args.target_R_mm, grid, known=known, regime=args.regime)
    result = {"target_R_mm": args.target_R_mm, "success": d.success, "message": d.message,
              "proposal": None if not d else {**base, "l_mm": d.params["l_mm"]},
              "R_mm": d.R_mm, "rel_error": None if not d else d.R_mm / args.target_R_mm - 1,
              "regime": d.regime, "simulations": [list(e) for e in d.evaluations]}
    if con is not None:
        con.close()
    if not d:
        raise AnalysisError(d.message, result=result)
    out.write_json("design.json", result)
    return result


def main(argv=None) -> int:
    """Entry point of ``design-accordion``."""
    return run(_parser(), _handler, argv)


if __name__ == "__main__":
    raise SystemExit(main())
