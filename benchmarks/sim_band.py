"""The crease-band model against the line hinge on the paper's N=13 patterns, at medium with holes.

    .venv/bin/python benchmarks/sim_band.py MODEL N L_MM W_MM T_MM [MODEL N L W T ...]

MODEL is ``band`` (``simulate(crease_band=True)``) or ``hinge``; each run is the strict half
model (no mirror check, as the paper's FEM) at ``--resolution medium`` with ``--holes`` (h_min
= r/3, h_max = w/3), folded from flat, and appends one JSON line (R, regime, twist contrast,
free-edge tips, energy, Newton iterations, DOFs, wall seconds, (Psi_edge - Psi0)^2) to
benchmarks/results/sim_band.jsonl.  The rows committed were made with these calls
(docs/sim.md, "The crease-band model").
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from accordion.pattern import Pattern
from sim.cli import summarize
from sim.simulate import simulate

OUT = Path(__file__).parent / "results" / "sim_band.jsonl"


def run(model: str, N: int, l: float, w: float, t: float) -> dict:
    p = Pattern(N=N, l=l, w=w, t=t)
    t0 = time.perf_counter()
    res = simulate(p, "medium", holes=True, crease_band=model == "band", half=True, mirror_check=False,
                   timeout=2400)
    wall = time.perf_counter() - t0
    s = summarize(res) if res.success else {}
    ev = s.get("regime_evidence") or {}
    return {"band": model == "band", "N": N, "l": l, "w": w, "t": t, "ok": bool(res.success), "R": s.get("R_mm"),
            "regime": s.get("regime"), "twist": ev.get("twist_contrast"), "edge": ev.get("edge_out_of_plane"),
            "E": res.energy.get("total") if res.energy else None, "nit": res.newton_iterations,
            "dofs": res.model.n_dofs, "s": round(wall, 1), "psi2": s.get("psi_edge_dev2_deg2")}


def main(argv: list[str]) -> None:
    if not argv or len(argv) % 5:
        raise SystemExit(__doc__)
    OUT.parent.mkdir(exist_ok=True)
    for i in range(0, len(argv), 5):
        m, N, l, w, t = argv[i:i + 5]
        row = run(m, int(N), float(l), float(w), float(t))
        print(json.dumps(row), flush=True)
        with open(OUT, "a") as fh:
            fh.write(json.dumps(row) + "\n")


if __name__ == "__main__":
    main(sys.argv[1:])
