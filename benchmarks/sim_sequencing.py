"""Mesh sequencing with and without the membrane relaxation of the carried state.

A converged state of one mesh is carried onto a finer one (``sim.transfer.transfer_state``)
and Newton finishes there (``simulate(start=)``).  The piecewise-linear interpolation
compresses the target triangles that straddle the source's kinked mesh lines; the
as-rigid-as-possible relaxation (``sim.transfer.relax_membrane``, ``relax`` iterations)
takes that strain out first.  For each row: the start's membrane energy, Newton iterations,
wall time, R and energy with ``relax = 0`` (the interpolation alone) and with the default.

    .venv/bin/python benchmarks/sim_sequencing.py [--paper]

``--paper`` adds the paper's N=13 l=60 w=14.3 pattern, medium without holes -> holes at
r/3 (24k DOFs, about a minute per variant here).  Writes benchmarks/results/sim_sequencing.md
(the numbers depend on the machine: rerun before quoting times).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from accordion.pattern import Pattern
from sim.assembly import evaluate
from sim.observables import measure_R
from sim.simulate import make_model, simulate
from sim.transfer import RELAX_ITERATIONS, transfer_state

OUT = Path(__file__).parent / "results"


def _cases(paper: bool):
    """(label, pattern, source kwargs, target kwargs) with sizes as fractions of the hole radius."""
    thick = Pattern(N=3, l=12.0, w=10.0, t=0.3)
    small = Pattern(N=3, l=12.0, w=10.0)
    five = Pattern(N=5, l=20.0, w=10.0)
    medium = {"resolution": "medium"}

    def holes(p, d):
        return {"holes": True, "sizes": (p.hole_radius / d, p.w / 3)}

    rows = [("N=3 l=12 w=10 t=0.3", thick, medium, holes(thick, 1), "medium without holes -> r/1"),
            ("N=3 l=12 w=10 t=0.3", thick, medium, holes(thick, 3), "medium without holes -> r/3"),
            ("N=3 l=12 w=10 t=0.3", thick, holes(thick, 3), holes(thick, 6), "r/3 -> r/6"),
            ("N=3 l=12 w=10 t=0.1", small, holes(small, 3), holes(small, 6), "r/3 -> r/6"),
            ("N=5 l=20 w=10 t=0.1", five, medium, holes(five, 3), "medium without holes -> r/3"),
            ("N=5 l=20 w=10 t=0.1", five, holes(five, 3), holes(five, 6), "r/3 -> r/6")]
    if paper:
        p = Pattern(N=13, l=60.0, w=14.3)
        rows.append(("N=13 l=60 w=14.3 t=0.1", p, medium, holes(p, 3), "medium without holes -> r/3"))
    return rows


KW = {"half": True, "mirror_check": False}


def _run(p, start, tgt, relax):
    import sim.transfer as transfer

    original = transfer.transfer_state

    def carried(x, source, target, pattern, fixed=None):
        return original(x, source, target, pattern, fixed, relax=relax)

    model = make_model(p, "medium", None, True, None, tgt["holes"], 0.0, tgt["sizes"])
    x0 = transfer_state(start.x, start.mesh, model.mesh, p, model.fixed, relax=relax)
    ev = evaluate(model, x0, 1.0, 1.0, order=0)
    membrane, total = 2.0 * ev.by_kind["membrane"], 2.0 * ev.energy
    transfer.transfer_state = carried
    try:
        t0 = time.perf_counter()
        res = simulate(p, start=start, **tgt, **KW)
        wall = time.perf_counter() - t0
    finally:
        transfer.transfer_state = original
    return {"membrane0": membrane, "total0": total, "nit": res.newton_iterations, "wall": wall,
            "R": measure_R(res)[0].R, "E": res.energy["total"], "E_membrane": res.energy["membrane"], "ok": res.success,
            "fallback": res.start["fallback"], "dofs": res.model.n_dofs}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--paper", action="store_true", help="add N=13 l=60 w=14.3 medium -> holes r/3")
    args = ap.parse_args()
    lines = ["# Mesh sequencing: the carried state relaxed or not", "",
             f"`python benchmarks/sim_sequencing.py{' --paper' if args.paper else ''}` (this file is its output). "
             "Half models, h_max = w/3, r the hole radius; the source folded by the protocol, the target "
             f"started from it with relax = 0 (interpolation only) and relax = {RELAX_ITERATIONS} "
             "(as-rigid-as-possible iterations, the default).  E_m, E: membrane and total energy (whole "
             "sheet, N mm) of the carried start and at the equilibrium.", "",
             "| pattern | from -> to | DOFs | E_m start: 0 / relaxed | E start: 0 / relaxed "
             "| iterations: 0 / relaxed | s: 0 / relaxed | R mm: 0 / relaxed | E N mm: 0 / relaxed "
             "| E_m at equilibrium |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for label, p, src, tgt, what in _cases(args.paper):
        start = simulate(p, **src, **KW)
        a = _run(p, start, tgt, 0)
        b = _run(p, start, tgt, RELAX_ITERATIONS)
        flag = "".join(" (fell back to the protocol)" for r in (a, b) if r["fallback"] or not r["ok"])
        row = (f"| {label} | {what} | {a['dofs']} | {a['membrane0']:.4g} / {b['membrane0']:.4g} | "
               f"{a['total0']:.4g} / {b['total0']:.4g} | {a['nit']} / {b['nit']} | {a['wall']:.1f} / {b['wall']:.1f} | "
               f"{a['R']:.6g} / {b['R']:.6g} | "
               f"{a['E']:.8g} / {b['E']:.8g} | {b['E_membrane']:.4g}{flag} |")
        lines.append(row)
        print(row, flush=True)
    OUT.mkdir(exist_ok=True)
    (OUT / "sim_sequencing.md").write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
