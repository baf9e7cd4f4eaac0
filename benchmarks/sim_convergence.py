"""R under refinement of the elements at the creases, with and without holes at the vertices.

    .venv/bin/python benchmarks/sim_convergence.py [--h-min 0.6 0.3 0.15 0.1 0.07] [--t-mm 0.1] [--sequenced]
    .venv/bin/python benchmarks/sim_convergence.py --faces [--t-mm 0.1] [--h-min-div 3] [--h-max-div 3 6 12 24 36]

N = 3, l = 12, w = 10 mm, h_max = w/3, half model; writes
benchmarks/results/sim_convergence.csv (t = 0.1 mm) or sim_convergence_t<t>.csv.
``--sequenced``: with holes only, every level after the first started from the one before
(mesh sequencing, ``simulate(start=)``, as ``--holes --resolution auto`` does), beside the
protocol from flat on the same meshes; writes ..._sequenced.csv.
``--faces``: with holes, the creases' elements kept at h_min = r / ``--h-min-div`` (r the
hole radius) and the faces' largest element refined, h_max = w / ``--h-max-div`` (the grading
h = h_min + 0.3 d from the creases, capped at h_max), each mesh folded from flat; writes
sim_convergence_faces_t<t>.csv.
``--band``: the crease-band model (``simulate(crease_band=True)``, holes, its band-aligned
mesh) on the grid h_min = r / ``--h-min-divs`` x h_max = w / ``--h-max-div``, each mesh
folded from flat; writes sim_convergence_band_t<t>.csv (the line-hinge model's rows on the
same sizes: sim_convergence_faces_t<t>.csv and sim_convergence_t<t>.csv).

    .venv/bin/python benchmarks/sim_convergence.py --band --t-mm 0.3 --h-min-divs 3 6 12 --h-max-div 3 12 24
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

from accordion.pattern import Pattern
from sim.observables import measure_R
from sim.simulate import simulate

OUT = Path(__file__).parent / "results"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--h-min", type=float, nargs="+", default=[0.6, 0.3, 0.15, 0.1, 0.07])
    ap.add_argument("--t-mm", type=float, default=0.1,
                    help="sheet thickness (S0 = 3 t, holes sqrt(2) S0); results go to "
                         "sim_convergence_t<t>.csv unless 0.1")
    ap.add_argument("--sequenced", action="store_true",
                    help="holes only: each level from the one before, beside the protocol from flat")
    ap.add_argument("--faces", action="store_true",
                    help="holes: refine the faces' largest element at a fixed h_min (below)")
    ap.add_argument("--h-min-div", type=float, default=3.0, help="--faces: h_min = r / this")
    ap.add_argument("--h-max-div", type=float, nargs="+", default=[3.0, 6.0, 12.0, 24.0, 36.0],
                    help="--faces: h_max = w / each")
    ap.add_argument("--band", action="store_true", help="the crease-band model on the grid below")
    ap.add_argument("--h-min-divs", type=float, nargs="+", default=[3.0, 6.0, 12.0],
                    help="--band: h_min = r / each")
    args = ap.parse_args()
    p = Pattern(N=3, l=12.0, w=10.0, t=args.t_mm)
    if args.faces:
        return _faces(p, args)
    if args.band:
        return _band(p, args)
    name = "sim_convergence.csv" if args.t_mm == 0.1 else f"sim_convergence_t{args.t_mm:g}.csv"
    runs = [(False, False), (True, False)]
    if args.sequenced:
        name = name.replace(".csv", "_sequenced.csv")
        runs = [(True, False), (True, True)]
    OUT.mkdir(exist_ok=True)
    rows = []
    for holes, sequenced in runs:
        prev = None
        for h_min in args.h_min:
            t0 = time.perf_counter()
            res = simulate(p, half=True, holes=holes, sizes=(h_min, p.w / 3), mirror_check=False, timeout=600,
                           start=prev if sequenced else None)
            prev = res if res.success else None
            row = {"holes": holes, "h_min_mm": h_min, "h_max_mm": p.w / 3, "n_dofs": res.model.n_dofs,
                   "converged": res.success, "R_mm": measure_R(res)[0].R if res.success else None,
                   "wall_s": time.perf_counter() - t0, "newton_iterations": res.newton_iterations}
            if args.sequenced:
                row.update({"sequenced": bool(res.start and not res.start["fallback"]),
                            "energy_Nmm": res.energy["total"] if res.success else None})
            rows.append(row)
            print(row, flush=True)
            _write(OUT / name, rows)


def _faces(p, args):
    OUT.mkdir(exist_ok=True)
    h_min = p.hole_radius / args.h_min_div
    rows = []
    for div in args.h_max_div:
        t0 = time.perf_counter()
        res = simulate(p, half=True, holes=True, sizes=(h_min, p.w / div), mirror_check=False, timeout=900)
        row = {"t_mm": p.t, "h_min_mm": h_min, "h_max_mm": p.w / div, "n_dofs": res.model.n_dofs,
               "converged": res.success, "R_mm": measure_R(res)[0].R if res.success else None,
               "energy_Nmm": res.energy["total"], "bending_Nmm": res.energy["bending"],
               "membrane_Nmm": res.energy["membrane"], "wall_s": time.perf_counter() - t0,
               "newton_iterations": res.newton_iterations}
        rows.append(row)
        print(row, flush=True)
        _write(OUT / f"sim_convergence_faces_t{p.t:g}.csv", rows)


def _band(p, args):
    OUT.mkdir(exist_ok=True)
    rows = []
    for div in args.h_max_div:
        for cdiv in args.h_min_divs:
            t0 = time.perf_counter()
            res = simulate(p, half=True, holes=True, crease_band=True, sizes=(p.hole_radius / cdiv, p.w / div),
                           mirror_check=False, timeout=1800)
            row = {"t_mm": p.t, "h_min_div": cdiv, "h_max_div": div, "h_min_mm": res.mesh.h_min,
                   "n_dofs": res.model.n_dofs, "converged": res.success,
                   "R_mm": measure_R(res)[0].R if res.success else None, "energy_Nmm": res.energy["total"],
                   "bending_Nmm": res.energy["bending"], "membrane_Nmm": res.energy["membrane"],
                   "wall_s": time.perf_counter() - t0, "newton_iterations": res.newton_iterations}
            rows.append(row)
            print(row, flush=True)
            _write(OUT / f"sim_convergence_band_t{p.t:g}.csv", rows)


def _write(path, rows):
    """All rows so far (rewritten after each run, so an interrupted study keeps its rows)."""
    with open(path, "w", newline="") as fh:
        wr = csv.DictWriter(fh, fieldnames=list(rows[-1]))
        wr.writeheader()
        wr.writerows(rows)


if __name__ == "__main__":
    main()
