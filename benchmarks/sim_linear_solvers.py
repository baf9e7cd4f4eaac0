"""Sparse direct solvers on the simulator's Hessians: PARDISO (the default), QDLDL, SuperLU, CHOLMOD.

One factorisation and solve of the Hessian of the paper's N=13 l=60 w=14.3 pattern (half
model) on meshes from 4k to 35k DOFs: medium and fine without holes, and the holes meshes of
``--holes --resolution auto`` (h_min = r, r/3, r/6, h_max = w/3).  The Hessian is taken at the
flat sheet with the seeded imperfection, at the first stage of the protocol (central crease at
20%).  PARDISO (MKL, through pypardiso: sim.newton.PardisoSolver, symmetric indefinite, two
threads in CNR mode) and QDLDL (sim.newton.LDLSolver) refactor with their symbolic analysis
reused, as in Newton;
SuperLU factors from scratch (scipy has no numeric-only refactorisation); CHOLMOD (supernodal
Cholesky of SuiteSparse, through cvxopt, which is GPL and not a dependency: the column is
left empty when cvxopt is not importable) reuses its symbolic analysis, and its time includes
handing the values over.  Best of three runs each.

    .venv/bin/python benchmarks/sim_linear_solvers.py   # -> benchmarks/results/sim_linear_solvers.md
    PYTHONPATH=/path/to/cvxopt .venv/bin/python benchmarks/sim_linear_solvers.py
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from accordion.pattern import Pattern
from sim.assembly import evaluate
from sim.newton import LDLSolver, PardisoSolver, _pardiso_available, superlu_solve
from sim.simulate import make_model

OUT = Path(__file__).parent / "results" / "sim_linear_solvers.md"


def _ms(t):
    """A time in s as ms for the table, '-' when not measured."""
    return "-" if t is None else f"{t * 1e3:.1f}"


def _e(r):
    return "-" if r is None else f"{r:.1e}"


def _best(fn, *args, n=3):
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        out = fn(*args)
        times.append(time.perf_counter() - t0)
    return min(times), out


def _cholmod(H):
    try:
        import cvxopt
        import cvxopt.cholmod as cm
    except ImportError:
        return None
    cm.options["supernodal"] = 2
    L = sp.tril(H).tocsc()
    L.sort_indices()
    n = H.shape[0]
    J = np.repeat(np.arange(n), np.diff(L.indptr))
    A = cvxopt.spmatrix(cvxopt.matrix(L.data), cvxopt.matrix(L.indices.astype(int)), cvxopt.matrix(J), (n, n))
    F = cm.symbolic(A, uplo="L")

    def solve(b):
        A.V = cvxopt.matrix(L.data)
        cm.numeric(A, F)
        x = cvxopt.matrix(b)
        cm.solve(F, x)
        return np.array(x).ravel()

    return solve


def main():
    p = Pattern(N=13, l=60.0, w=14.3)
    r = p.hole_radius
    cases = [("medium", dict(resolution="medium")), ("fine", dict(resolution="fine"))]
    cases += [(f"holes h_min=r/{d:g}", dict(resolution="medium", holes=True, sizes=(r / d, p.w / 3)))
              for d in (1, 3, 6)]
    rng = np.random.default_rng(0)
    rows = []
    for label, kw in cases:
        m = make_model(p, half=True, **kw)
        x = m.mesh.vertices.copy()
        x[:, 2] += 1e-3 * rng.uniform(-1.0, 1.0, len(x))
        H = evaluate(m, x, 0.2, 0.0, order=2).hess.tocsc()
        b = rng.normal(size=H.shape[0])
        ldl = LDLSolver()
        ldl(H, b)  # symbolic analysis once, as in a Newton solve
        t_q, xq = _best(ldl, H, b)
        t_s, xs = _best(superlu_solve, H, b, n=1 if H.shape[0] > 20000 else 3)
        if _pardiso_available():
            pard = PardisoSolver()
            pard(H, b)  # analysis once
            t_p, xp = _best(pard, H, b)
        else:
            t_p, xp = None, None
        chol = _cholmod(H)
        t_c, xc = _best(chol, b) if chol else (None, None)
        res = float(np.linalg.norm(H @ xq - b) / np.linalg.norm(b))
        res_c = None if xc is None else float(np.linalg.norm(H @ xc - b) / np.linalg.norm(b))
        res_p = None if xp is None else float(np.linalg.norm(H @ xp - b) / np.linalg.norm(b))
        rows.append((label, m.n_dofs, H.nnz, t_p, t_q, t_s, t_c, res_p, res, res_c))
        print(f"{label}: {m.n_dofs} DOFs, PARDISO / QDLDL / SuperLU / CHOLMOD {_ms(t_p)} / {_ms(t_q)} / "
              f"{_ms(t_s)} / {_ms(t_c)} ms", flush=True)
    lines = ["# Sparse direct solvers on the simulator's Hessians", "",
             "`.venv/bin/python benchmarks/sim_linear_solvers.py` (N=13 l=60 w=14.3, half model, Hessian at "
             "the flat sheet at stage (20%, 0%); one factorisation + solve, best of three; this 2-core machine).",
             "", "| mesh | DOFs | nnz(H) | PARDISO (ms) | QDLDL (ms) | SuperLU (ms) | CHOLMOD supernodal (ms) "
             "| relative residual PARDISO / QDLDL / CHOLMOD |", "|---|---|---|---|---|---|---|---|"]

    for label, n, nnz, t_p, t_q, t_s, t_c, res_p, res, res_c in rows:
        lines.append(f"| {label} | {n} | {nnz} | {_ms(t_p)} | {_ms(t_q)} | {_ms(t_s)} | {_ms(t_c)} | "
                     f"{_e(res_p)} / {_e(res)} / {_e(res_c)} |")
    OUT.write_text("\n".join(lines) + "\n")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
