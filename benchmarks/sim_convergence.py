"""R under refinement of the elements at the creases, with and without holes at the vertices.

    .venv/bin/python benchmarks/sim_convergence.py [--h-min 0.6 0.3 0.15 0.1 0.07]

N = 3, l = 12, w = 10 mm, h_max = w/3; writes benchmarks/results/sim_convergence.csv.
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

from accordion.pattern import Pattern
from sim.assembly import build_model
from sim.boundary import rigid_constraints
from sim.mesh import build_mesh, graded_nodes
from sim.observables import measure_R
from sim.simulate import simulate

OUT = Path(__file__).parent / "results"


def _model(p: Pattern, h_min: float, h_max: float, holes: bool):
    import math

    import numpy as np

    xr = graded_nodes(0.0, p.l, h_min, h_max)
    xs = np.concatenate([-xr[::-1], xr[1:]])
    yf = graded_nodes(0.0, p.w, h_min, h_max)
    nf = (p.N + 1) // 2
    ys = np.concatenate([[0.0]] + [i * p.w + yf[1:] for i in range(nf)])
    mesh = build_mesh(xs, ys, p, nf * p.w, "diagonal", p.vertices() if holes else None,
                      math.sqrt(2) * p.S0)
    return build_model(mesh, E=p.E, nu=p.nu, t=p.t, psi0=p.psi0, S0=p.S0, fixed=rigid_constraints(mesh, p.l))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--h-min", type=float, nargs="+", default=[0.6, 0.3, 0.15, 0.1, 0.07])
    args = ap.parse_args()
    p = Pattern(N=3, l=12.0, w=10.0)
    OUT.mkdir(exist_ok=True)
    rows = []
    for holes in (False, True):
        for h_min in args.h_min:
            t0 = time.perf_counter()
            res = simulate(p, model=_model(p, h_min, p.w / 3, holes), timeout=600)
            row = {"holes": holes, "h_min_mm": h_min, "h_max_mm": p.w / 3, "n_dofs": res.model.n_dofs,
                   "converged": res.success, "R_mm": measure_R(res)[0].R if res.success else None,
                   "wall_s": time.perf_counter() - t0, "newton_iterations": res.newton_iterations}
            rows.append(row)
            print(row, flush=True)
            with open(OUT / "sim_convergence.csv", "w", newline="") as fh:
                wr = csv.DictWriter(fh, fieldnames=list(row))
                wr.writeheader()
                wr.writerows(rows)


if __name__ == "__main__":
    main()
