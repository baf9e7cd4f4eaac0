"""The paper's trends measured on refined meshes: holes at the vertices, elements at the
creases a fraction of the hole radius (tests/sim/test_convergence.py, sim_convergence.py).

    .venv/bin/python benchmarks/sim_converged.py thickness        # N=3 l=12 w=10, t = 0.05 .. 0.3 mm
    .venv/bin/python benchmarks/sim_converged.py thickness_faces  # the same with h_max = w/24, w/36
    .venv/bin/python benchmarks/sim_converged.py scaling          # t = 0.3 mm, N=5, l x w grid

"thickness" and "scaling" keep the faces' largest element at w/3, which (measured 2026-12-14,
sim_convergence.py --faces) leaves R 11-12% high on N=3 l=12 w=10: they are converged in the
creases' element size only.  "thickness_faces" refines the faces too.

Each run is one row of benchmarks/results/sim_converged_<part>.csv, written as it finishes;
a rerun skips the rows already there (delete the file to start again).  Strict half model
(no mirror check), 20% protocol, h_max = w / H_MAX_DIV, h_min = sqrt(2) S0 / DIV.
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path

import numpy as np

from accordion.pattern import Pattern
from sim.cli import summarize
from sim.simulate import simulate

OUT = Path(__file__).parent / "results"
KEYS = ["N", "l_mm", "w_mm", "t_mm", "h_min_div", "h_max_div", "h_min_mm", "n_dofs", "converged", "R_mm",
        "psi_edge_dev2_deg2", "newton_iterations", "wall_s", "regime", "edge_out_of_plane", "twist_contrast"]


def run(N: int, l: float, w: float, t: float, div: float, h_max_div: float) -> dict:
    p = Pattern(N=N, l=l, w=w, t=t)
    h_min = p.hole_radius / div
    t0 = time.perf_counter()
    res = simulate(p, half=True, holes=True, sizes=(h_min, w / h_max_div), mirror_check=False, timeout=1800)
    wall = round(time.perf_counter() - t0, 1)
    s = summarize(res, "sizes") if res.success else {}
    reg = s.get("regime_evidence", {})
    return {"N": N, "l_mm": l, "w_mm": w, "t_mm": t, "h_min_div": div, "h_max_div": h_max_div, "h_min_mm": h_min,
            "n_dofs": res.model.n_dofs, "converged": bool(res.success), "R_mm": s.get("R_mm"),
            "psi_edge_dev2_deg2": s.get("psi_edge_dev2_deg2"), "newton_iterations": res.newton_iterations,
            "wall_s": wall, "regime": reg.get("regime"), "edge_out_of_plane": reg.get("edge_out_of_plane"),
            "twist_contrast": reg.get("twist_contrast")}


PARTS = {
    "thickness": [(3, 12.0, 10.0, t, 6.0, 3.0) for t in (0.3, 0.2, 0.1, 0.05)],
    "thickness_faces": [(3, 12.0, 10.0, t, 6.0, d) for t in (0.3, 0.2, 0.1, 0.05) for d in (24.0, 36.0)],
    "scaling": [(5, l, w, 0.3, 4.5, 3.0) for w, ls in ((10.0, (15.0, 30.0, 60.0)), (20.0, (15.0, 30.0))) for l in ls],
}


def _done(path: Path) -> list[dict]:
    if not path.exists():
        return []
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _key(row) -> tuple:
    """A CSV row's case; rows written before the h_max_div column had w/3."""
    return tuple(float(row.get(k) or 3.0) if k == "h_max_div" else float(row[k])
                 for k in ("N", "l_mm", "w_mm", "t_mm", "h_min_div", "h_max_div"))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("part", choices=sorted(PARTS))
    args = ap.parse_args()
    OUT.mkdir(exist_ok=True)
    path = OUT / f"sim_converged_{args.part}.csv"
    rows = _done(path)
    have = {_key(r) for r in rows}
    for case in PARTS[args.part]:
        if tuple(float(c) for c in case) in have:
            continue
        print(f"running N={case[0]} l={case[1]} w={case[2]} t={case[3]} h_min=r/{case[4]} h_max=w/{case[5]}",
              file=sys.stderr, flush=True)
        row = run(*case)
        print(row, flush=True)
        rows.append(row)
        with open(path, "w", newline="") as fh:
            wr = csv.DictWriter(fh, fieldnames=KEYS)
            wr.writeheader()
            wr.writerows(rows)
    if args.part == "scaling":
        _fit(rows)


def _fit(rows: list[dict]) -> None:
    """Least-squares exponents of R = C w^a l^b over the converged rows."""
    ok = [r for r in rows if str(r["converged"]) == "True" and r["R_mm"] not in (None, "")]
    if len(ok) < 3:
        return
    A = np.column_stack([np.ones(len(ok)), np.log([float(r["w_mm"]) for r in ok]),
                         np.log([float(r["l_mm"]) for r in ok])])
    coef, *_ = np.linalg.lstsq(A, np.log([float(r["R_mm"]) for r in ok]), rcond=None)
    print(f"R ~ w^{coef[1]:.3f} l^{coef[2]:.3f} over {len(ok)} runs (paper: w^0.667 l^0.333)")


if __name__ == "__main__":
    main()
