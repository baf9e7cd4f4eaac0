"""The paper's trends measured on refined meshes: holes at the vertices, elements at the
creases a fraction of the hole radius (tests/sim/test_convergence.py, sim_convergence.py).

    .venv/bin/python benchmarks/sim_converged.py thickness        # N=3 l=12 w=10, t = 0.05 .. 0.3 mm
    .venv/bin/python benchmarks/sim_converged.py thickness_faces  # the same with h_max = w/24, w/36
    .venv/bin/python benchmarks/sim_converged.py scaling          # t = 0.3 mm, N=5, l x w grid
    .venv/bin/python benchmarks/sim_converged.py scaling_faces    # the same with h_max = w/12, w/24 (w/36)
    .venv/bin/python benchmarks/sim_converged.py scaling_t0.1     # t = 0.1 mm, h_min = r/3, h_max = w/12

"thickness" and "scaling" keep the faces' largest element at w/3, which (measured 2026-12-14,
sim_convergence.py --faces) leaves R 11-12% high on N=3 l=12 w=10: they are converged in the
creases' element size only.  "thickness_faces" and "scaling_faces" refine the faces too
("scaling_faces": w/36 only on the 20 mm faces; on 10 mm faces w/36 is below h_min = r/4.5).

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
        "psi_edge_dev2_deg2", "newton_iterations", "wall_s", "regime", "edge_out_of_plane", "twist_contrast",
        "crease_zigzag", "energy_total_Nmm", "energy_bending_Nmm", "energy_membrane_Nmm", "energy_creases_Nmm"]


def run(N: int, l: float, w: float, t: float, div: float, h_max_div: float) -> dict:
    """One folding from flat; its CSV row (R_mm null where the crease zig-zags: accordion.measure)."""
    p = Pattern(N=N, l=l, w=w, t=t)
    h_min = p.hole_radius / div
    t0 = time.perf_counter()
    res = simulate(p, half=True, holes=True, sizes=(h_min, w / h_max_div), mirror_check=False, timeout=1800)
    wall = round(time.perf_counter() - t0, 1)
    s = summarize(res, "sizes") if res.success else {}
    reg = s.get("regime_evidence", {})
    e = {k: float(v) for k, v in res.energy.items()}
    return {"N": N, "l_mm": l, "w_mm": w, "t_mm": t, "h_min_div": div, "h_max_div": h_max_div, "h_min_mm": h_min,
            "n_dofs": res.model.n_dofs, "converged": bool(res.success), "R_mm": s.get("R_mm"),
            "psi_edge_dev2_deg2": s.get("psi_edge_dev2_deg2"), "newton_iterations": res.newton_iterations,
            "wall_s": wall, "regime": reg.get("regime"), "edge_out_of_plane": reg.get("edge_out_of_plane"),
            "twist_contrast": reg.get("twist_contrast"), "crease_zigzag": s.get("crease_zigzag"),
            "energy_total_Nmm": e.get("total"), "energy_bending_Nmm": e.get("bending"),
            "energy_membrane_Nmm": e.get("membrane"),
            "energy_creases_Nmm": sum(v for k, v in e.items() if k.startswith("crease"))}


_SCALING_LW = ((10.0, (15.0, 30.0, 60.0)), (20.0, (15.0, 30.0)))
PARTS = {
    "thickness": [(3, 12.0, 10.0, t, 6.0, 3.0) for t in (0.3, 0.2, 0.1, 0.05)],
    "thickness_faces": [(3, 12.0, 10.0, t, 6.0, d) for t in (0.3, 0.2, 0.1, 0.05) for d in (24.0, 36.0)],
    "scaling": [(5, l, w, 0.3, 4.5, 3.0) for w, ls in _SCALING_LW for l in ls],
    "scaling_faces": [(5, l, w, 0.3, 4.5, d) for d in (12.0, 24.0, 36.0) for w, ls in _SCALING_LW for l in ls
                      if w / d >= Pattern(N=5, l=l, w=w, t=0.3).hole_radius / 4.5],
    # the paper's thickness: creases at r/3 (medium's holes mesh), faces at w/12
    "scaling_t0.1": [(5, l, w, 0.1, 3.0, 12.0) for w, ls in ((10.0, (15.0, 30.0, 45.0, 60.0)), (20.0, (30.0, 60.0)))
                     for l in ls],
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
        _write(path, rows)
    if args.part.startswith("scaling"):
        for d in sorted({_key(r)[5] for r in rows}):
            _fit([r for r in rows if _key(r)[5] == d], f"h_max = w/{d:g}")
        finest = {}
        for r in rows:  # each geometry's finest faces
            k = _key(r)[:5]
            if k not in finest or _key(r)[5] > _key(finest[k])[5]:
                finest[k] = r
        _fit(list(finest.values()), "each geometry's finest faces")


def _write(path: Path, rows: list[dict]) -> None:
    with open(path, "w", newline="") as fh:
        wr = csv.DictWriter(fh, fieldnames=KEYS)
        wr.writeheader()
        wr.writerows(rows)


def _fit(rows: list[dict], label: str) -> None:
    """Least-squares exponents of R = C w^a l^b over the converged rows."""
    ok = [r for r in rows if str(r["converged"]) == "True" and r["R_mm"] not in (None, "")]
    if len(ok) < 3 or len({float(r["w_mm"]) for r in ok}) < 2 or len({float(r["l_mm"]) for r in ok}) < 2:
        return
    A = np.column_stack([np.ones(len(ok)), np.log([float(r["w_mm"]) for r in ok]),
                         np.log([float(r["l_mm"]) for r in ok])])
    coef, *_ = np.linalg.lstsq(A, np.log([float(r["R_mm"]) for r in ok]), rcond=None)
    print(f"{label}: R ~ w^{coef[1]:.3f} l^{coef[2]:.3f} over {len(ok)} runs (paper: w^0.667 l^0.333)")


if __name__ == "__main__":
    main()
