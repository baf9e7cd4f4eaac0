"""Newton's method with a backtracking line search and a sparse direct solver.

Each iteration solves H d = -g with a sparse direct factorisation of H, its symbolic
analysis done once per sparsity pattern and only the numeric factorisation per iteration:
by default (where MKL has wheels: x86-64) MKL PARDISO's supernodal LDL^T with Bunch-Kaufman
pivoting (:class:`PardisoSolver`), elsewhere QDLDL's simplicial LDL^T without pivots
(Stellato et al., the OSQP project's solver, AMD ordering; :class:`LDLSolver`), either
falling back to SuperLU (:func:`superlu_solve`) when a pivot vanishes or the residual is
poor.  Measured per factorisation and solve on the N=13 l=60 w=14.3 half model's Hessians
(benchmarks/results/sim_linear_solvers.md, 2026-12-13): PARDISO 3.0x faster than QDLDL at
4k DOFs, 5.4x at 24k, 6.6x at 34k; SuperLU (MMD on A^T + A, diagonal pivots) 1.2-25x slower
than PARDISO; CHOLMOD's supernodal Cholesky (:class:`CholmodSolver`, opt-in because cvxopt
is GPL-3) 1.3-2.2x faster than PARDISO where H is positive definite.  Earlier, on the 4k-DOF
medium Hessian: cholespy/CHOLMOD 65 ms with its analysis redone per call, RCM + LAPACK banded
Cholesky 53 ms, against QDLDL's 24.
When d is not a descent direction (H indefinite, e.g. near a saddle or a buckling point)
the system is shifted, (H + lambda D) d = -g with D = |diag H| and lambda increased
tenfold until d descends (Levenberg-Marquardt / Nocedal & Wright, Numerical Optimization,
2nd ed., section 3.4, "modified Newton").  The step is accepted by the Armijo rule on the
energy (Nocedal & Wright Alg. 3.1, c1 = 1e-4, halving).

Convergence criterion: ||g||_inf <= gtol (a force, N, on the free DOFs).  Failure is a
result (``success=False`` with the residual), never an exception.
"""

from __future__ import annotations

import copy
import ctypes
import functools
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = ["LDLSolver", "CholmodSolver", "PardisoSolver", "LINEAR_SOLVERS", "NewtonResult", "newton",
           "resolve_linear_solver", "superlu_solve"]

log = logging.getLogger("creaselab.sim")

ARMIJO_C1 = 1e-4
MAX_HALVINGS = 40
#: below this change, relative to the energy, an energy difference is rounding: the line
#: search then judges a step by the residual instead (:func:`newton`)
ENERGY_NOISE = 1e-12
#: halvings tried by that residual test, the residual cut it asks and the energy rise (in
#: units of ENERGY_NOISE |E|) it allows
RESIDUAL_HALVINGS = 8
RESIDUAL_CUT = 0.9
RESIDUAL_RISE = 10.0
#: seconds between progress lines (INFO) inside one Newton solve: a stage of a fine or holes
#: mesh can run for minutes (N=13 l=60 w=14.3 --holes: no line for over 5 min, 2026-12-13)
PROGRESS_S = 15.0
MAX_SHIFTS = 12


@dataclass(frozen=True)
class NewtonResult:
    """Outcome of :func:`newton`.

    Attributes
    ----------
    x : (n,) float ndarray
        Last iterate.
    success : bool
    message : str
    nit : int
        Newton iterations done.
    residual_norm : float
        ||g||_inf at x, N.
    energy : float
        At x, N mm.
    n_shifted : int
        Iterations where negative curvature forced a shifted system.
    history : list of dict
        Per iteration: energy, residual, alpha (line-search step), shift.
    t_solve, t_eval : float
        Seconds spent in the linear solver and in energy evaluations.
    """

    x: np.ndarray
    success: bool
    message: str
    nit: int
    residual_norm: float
    energy: float
    n_shifted: int = 0
    history: list = field(default_factory=list)
    t_solve: float = 0.0
    t_eval: float = 0.0

    def __bool__(self) -> bool:
        return bool(self.success)


#: accepted solutions: relative residual ||A x - b|| / ||b||, or normwise backward error
#: ||A x - b||_inf / (||A||_inf ||x||_inf + ||b||_inf) (Higham, Accuracy and Stability of
#: Numerical Algorithms, 2nd ed., Thm. 7.1), at most these.  The backward error is what a
#: stable factorisation guarantees; the relative residual alone refused every solver on the
#: ill-conditioned flat holes Hessians (N=13 l=60 w=14.3 at h_min = r/6: PARDISO, QDLDL and
#: CHOLMOD all 1.6-1.9e-8 with backward errors of 7e-17, 2026-12-13), each then redone by
#: SuperLU (3.8 s).  A factorisation without pivots that went wrong leaves both large.
REL_RESIDUAL = 1e-8
BACKWARD_ERROR = 1e-12


def _solved(A: sp.spmatrix, x: np.ndarray, b: np.ndarray) -> bool:
    """x is finite and solves A x = b to a relative residual of REL_RESIDUAL or a normwise
    backward error of BACKWARD_ERROR."""
    if not np.all(np.isfinite(x)):
        return False
    r = A @ x - b
    if np.linalg.norm(r) <= REL_RESIDUAL * max(np.linalg.norm(b), 1e-300):
        return True
    norm_A = float(np.max(abs(A).sum(axis=1))) if sp.issparse(A) else float(np.max(np.sum(np.abs(A), axis=1)))
    return bool(np.max(np.abs(r)) <= BACKWARD_ERROR * (norm_A * np.max(np.abs(x)) + np.max(np.abs(b))))


def _sorted_csr(H: sp.spmatrix) -> tuple[sp.csr_matrix, tuple]:
    """H as CSR with sorted indices, and a key of its sparsity pattern."""
    A = H.tocsr() if sp.issparse(H) else sp.csr_matrix(H)
    if not A.has_sorted_indices:
        A = A.sorted_indices()
    return A, (A.shape, A.nnz, hash(A.indptr.tobytes()), hash(A.indices.tobytes()))


def _csr_triangle(A: sp.csr_matrix, lower: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The lower (or upper) triangle of a CSR matrix with sorted indices, diagonal included, as
    (mask of A.data, its column indices, its row pointer): its values for new data with the
    same pattern are ``A.data[mask]``."""
    rows = np.repeat(np.arange(A.shape[0]), np.diff(A.indptr))
    mask = A.indices <= rows if lower else A.indices >= rows
    indptr = np.concatenate([[0], np.cumsum(np.bincount(rows[mask], minlength=A.shape[0]))])
    return mask, A.indices[mask], indptr


def superlu_solve(H: sp.spmatrix, b: np.ndarray) -> np.ndarray:
    """Solve H x = b with SuperLU: symmetric minimum-degree ordering and diagonal pivots.

    SymmetricMode with diag_pivot_thresh = 0 keeps the fill of the symmetric ordering:
    measured on a 4,000-DOF accordion Hessian (benchmarks/sim_speed_accuracy.py has the
    numbers), 0.05 s against 0.15 s (COLAMD, partial pivoting) and 0.58 s (MMD, partial
    pivoting).  If the diagonal pivots fail the factorisation is redone with pivoting.
    """
    A = sp.csc_matrix(H)
    try:
        lu = spla.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       options={"SymmetricMode": True})
        x = lu.solve(b)
        if _solved(A, x, b):
            return x
    except RuntimeError:
        pass
    return spla.splu(A, permc_spec="COLAMD").solve(b)


class LDLSolver:
    """Solve H x = b by a sparse LDL^T factorisation (QDLDL), reusing the symbolic analysis.

    Newton's Hessians keep one sparsity pattern, so the ordering (AMD) and elimination tree
    are computed at the first call and every later call with the same pattern only refactors
    the values (``qdldl.Solver.update``).  No pivoting: when a pivot vanishes, the solution
    is not finite or neither its relative residual nor its backward error is small
    (:func:`_solved`; an indefinite matrix badly factored without pivots), the system is
    solved by :func:`superlu_solve` instead.
    """

    def __init__(self):
        self._solver = None
        self._key = None
        self._upper = None

    def _factor(self, H: sp.spmatrix) -> sp.csr_matrix:
        """Factor H (numeric refactorisation when its pattern is the last one's); returns H
        as CSR.  Raises RuntimeError or ValueError when a pivot vanishes."""
        import qdldl

        A, key = _sorted_csr(H)
        if key != self._key:
            # H is symmetric: the CSR arrays of its lower triangle are the CSC arrays of its
            # upper triangle, which is what QDLDL factors (no transposition per iteration)
            self._upper = _csr_triangle(A, lower=True)
            self._solver = self._key = None
        mask, indices, indptr = self._upper
        U = sp.csc_matrix((A.data[mask], indices, indptr), shape=A.shape)
        try:
            if self._solver is not None:
                self._solver.update(U, upper=True)
            else:
                self._solver = qdldl.Solver(U, upper=True)
                self._key = key
        except (RuntimeError, ValueError):
            self._solver = self._key = None
            raise
        return A

    def __call__(self, H: sp.spmatrix, b: np.ndarray) -> np.ndarray:
        try:
            A = self._factor(H)
            x = self._solver.solve(b)
            if _solved(A, x, b):
                return x
        except (RuntimeError, ValueError):
            A = sp.csr_matrix(H)
        return superlu_solve(A, b)

    def negative_pivots(self, H: sp.spmatrix) -> int:
        """Number of negative pivots of H's LDL^T factorisation: its count of negative
        eigenvalues (Sylvester's law of inertia); -1 when it cannot be factored without pivots."""
        try:
            self._factor(H)
        except (RuntimeError, ValueError):
            return -1
        return int(np.sum(self._solver.factors()[1] < 0))


class CholmodSolver(LDLSolver):
    """Solve H x = b by CHOLMOD's supernodal Cholesky factorisation (SuiteSparse, through
    cvxopt), reusing its symbolic analysis; an H that is not positive definite (a saddle, a
    shifted system still indefinite) goes to :class:`LDLSolver` instead, as does a poor residual.

    Opt-in (``simulate(linear_solver='cholmod')``, ``--linear-solver cholmod``): CHOLMOD's
    supernodal module and cvxopt are GPL-3, creaselab is BSD-3, so cvxopt is not a dependency.
    Measured (benchmarks/results/sim_linear_solvers.md, one factorisation + solve on the N=13
    l=60 w=14.3 half model): 3965 DOFs 8.7 ms against QDLDL's 25.8, 24281 DOFs (holes, r/3)
    116 ms against 724, 33863 DOFs (r/6) 173 ms against 5094.  Directions differ from QDLDL's
    by rounding only, which on a sheet with several equilibria can change the one reached.
    """

    def __init__(self):
        super().__init__()
        import cvxopt  # noqa: F401  (ImportError here, before any work)

        self._chol = None  # (pattern key, lower-triangle mask, order, cvxopt matrix, symbolic factor)

    def __call__(self, H: sp.spmatrix, b: np.ndarray) -> np.ndarray:
        import cvxopt
        import cvxopt.cholmod as cholmod

        A, key = _sorted_csr(H)
        if self._chol is None or self._chol[0] != key:
            n = A.shape[0]
            rows = np.repeat(np.arange(n), np.diff(A.indptr))
            mask = A.indices <= rows  # lower triangle, (row, col) = (rows, indices)
            r, c = rows[mask], A.indices[mask]
            order = np.lexsort((r, c))  # cvxopt keeps its values column by column, rows sorted
            M = cvxopt.spmatrix(cvxopt.matrix(A.data[mask][order]), cvxopt.matrix(r[order].astype(int)),
                                cvxopt.matrix(c[order].astype(int)), (n, n))
            cholmod.options["supernodal"] = 2
            self._chol = (key, mask, order, M, cholmod.symbolic(M, uplo="L"))
        _, mask, order, M, F = self._chol
        M.V = cvxopt.matrix(A.data[mask][order])
        try:
            cholmod.numeric(M, F)
        except ArithmeticError:  # not positive definite
            return super().__call__(A, b)
        x = cvxopt.matrix(np.asarray(b, float))
        cholmod.solve(F, x)
        x = np.array(x).ravel()
        if _solved(A, x, b):
            return x
        return super().__call__(A, b)


class PardisoSolver(LDLSolver):
    """Solve H x = b by MKL PARDISO's supernodal LDL^T for symmetric indefinite matrices
    (mtype -2: Bunch-Kaufman pivoting inside supernodes, METIS nested-dissection ordering,
    Schenk & Gaertner, Future Gener. Comput. Syst. 20, 2004), through pypardiso, with the
    symbolic analysis (phase 11) done once per sparsity pattern and only the numeric
    factorisation (phase 22) and the solve (phase 33) per call.

    A perturbed pivot (a singular or nearly singular H), a PARDISO error or a poor residual
    (:func:`_solved`) sends the system to :class:`LDLSolver` (QDLDL, then SuperLU); the
    inertia (:meth:`negative_pivots`) is PARDISO's count of negative pivots when no pivot
    was perturbed, QDLDL's otherwise.  Two threads in PARDISO's conditional numerical
    reproducibility mode (iparm[33]): with free threading the solutions of an indefinite
    24k-DOF Hessian differed in their last bits between runs (2026-12-13), which on a sheet
    with several equilibria can change the one reached; in CNR mode they were identical in
    every run, at 82-88 ms against 82-84 ms free (one thread: 98-101 ms; at 4k DOFs 5.5-8.0,
    4.5-4.8 and 13.7-14.2 ms), and the same with one thread running as with two.  Measured
    (benchmarks/results/sim_linear_solvers.md, one numeric factorisation + solve on the N=13
    l=60 w=14.3 half model's Hessians): 3.0x faster than QDLDL at 4k DOFs, 5.4x at 24k and
    6.6x at 34k (holes); CHOLMOD's supernodal Cholesky (GPL) is 1.3-2.2x faster still where H
    is positive definite.  MKL is under Intel's Simplified Software License (redistributable,
    not open source) and pypardiso is BSD-3: a dependency on x86-64, where MKL has wheels;
    elsewhere QDLDL is used.
    """

    MTYPE = -2  # real symmetric indefinite
    #: threads PARDISO runs (sweep-accordion's workers set 1: they fill the cores themselves)
    THREADS = 2
    #: CNR mode computes the bits of this many threads whatever THREADS is (measured equal for
    #: 1 and 2 threads on 4k- and 24k-DOF indefinite Hessians, 2026-12-13); 0: free threading
    CNR_THREADS = 2
    _MKL_DOMAIN_PARDISO = 4

    def __init__(self):
        super().__init__()
        _pardiso_template()  # ImportError here, before any work
        self._ps = None
        self._pkey = None
        self._pupper = None
        #: the matrix (CSR, sorted) of the last analysis (phase 11): its symmetric scaling and
        #: weighted matching depend on the values, so the numeric factorisations after it
        #: depend on which matrix it was; a resumed folding replays it (:meth:`replay_analysis`)
        self.analysed = None

    def __del__(self):
        if getattr(self, "_ps", None) is not None:
            try:
                self._ps.free_memory(everything=True)
            except Exception:  # noqa: BLE001  (interpreter shutdown: nothing to free)
                pass

    def _pardiso(self, phase: int, U: sp.csr_matrix, b: np.ndarray) -> np.ndarray:
        self._ps.set_phase(phase)
        return self._ps._call_pardiso(U, b)

    def _pfactor(self, H: sp.spmatrix, b: np.ndarray) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        """Numeric factorisation of H (analysis when its pattern is new); returns (H as CSR,
        its upper triangle).  Raises pypardiso's PyPardisoError on failure."""
        A, key = _sorted_csr(H)
        if key != self._pkey:
            if self._ps is not None:
                self._ps.free_memory(everything=True)
            mask, indices, indptr = _csr_triangle(A, lower=False)  # PARDISO's symmetric types: CSR upper
            self._pupper = (mask, indices.astype(np.int32), indptr.astype(np.int32))
            ps = self._ps = _new_pardiso(self.MTYPE)
            ps.libmkl.MKL_Domain_Set_Num_Threads(ctypes.c_int(self.THREADS), ctypes.c_int(self._MKL_DOMAIN_PARDISO))
            ps.iparm[33] = self.CNR_THREADS  # the bits of this many threads
            ps.set_iparm(1, 1)    # iparm given here, not PARDISO's defaults
            ps.set_iparm(2, 2)    # METIS nested dissection
            ps.set_iparm(10, 8)   # perturb pivots below 1e-8 ||A|| (counted in iparm[13])
            ps.set_iparm(11, 1)   # symmetric scaling and
            ps.set_iparm(13, 1)   # weighted matching, as recommended for symmetric indefinite systems
            self._pkey = None
            mask, indices, indptr = self._pupper
            U = sp.csr_matrix((A.data[mask], indices, indptr), shape=A.shape)
            self._pardiso(11, U, b)
            self._pkey = key
            self.analysed = A.copy()  # (the Hessian's buffers may be reused by later evaluations)
        mask, indices, indptr = self._pupper
        U = sp.csr_matrix((A.data[mask], indices, indptr), shape=A.shape)
        self._pardiso(22, U, b)
        return A, U

    def __call__(self, H: sp.spmatrix, b: np.ndarray) -> np.ndarray:
        from pypardiso.pardiso_wrapper import PyPardisoError

        b = np.asarray(b, float)
        try:
            A, U = self._pfactor(H, b)
            if self._ps.iparm[13] == 0:  # no perturbed pivot
                x = self._pardiso(33, U, b)
                if _solved(A, x, b):
                    return x
        except PyPardisoError:
            self._pkey = None
            A = H
        return super().__call__(A, b)

    def replay_analysis(self, A: sp.spmatrix) -> None:
        """Analyse ``A`` (phase 11) as if it had been this solver's first matrix: later
        factorisations of matrices with its pattern then reuse that analysis, as in the run
        that analysed ``A`` (sim.checkpoint: a resumed folding's bits)."""
        from pypardiso.pardiso_wrapper import PyPardisoError

        self._pkey = None
        try:
            self._pfactor(A, np.zeros(A.shape[0]))
        except PyPardisoError:
            self._pkey = None

    def factorized(self, H: sp.spmatrix) -> Callable:
        """``solve(b)`` for H factored once by PARDISO (phase 33 per call; SuperLU's when a
        pivot was perturbed or PARDISO failed): many right-hand sides, as a shift-invert
        eigensolver needs.  Use a solver of its own: a later call of this one refactors."""
        from pypardiso.pardiso_wrapper import PyPardisoError

        try:
            _, U = self._pfactor(H, np.zeros(H.shape[0]))
        except PyPardisoError:
            self._pkey = None
            U = None
        if U is None or self._ps.iparm[13] != 0:
            return spla.splu(sp.csc_matrix(H)).solve
        return lambda b: self._pardiso(33, U, np.asarray(b, float))

    def negative_pivots(self, H: sp.spmatrix) -> int:
        """Number of negative eigenvalues of H (PARDISO's inertia; QDLDL's when a pivot was
        perturbed); -1 when it cannot be told."""
        from pypardiso.pardiso_wrapper import PyPardisoError

        try:
            self._pfactor(H, np.zeros(H.shape[0]))
        except PyPardisoError:
            self._pkey = None
            return super().negative_pivots(H)
        iparm = self._ps.iparm
        if iparm[13] == 0 and iparm[21] + iparm[22] == H.shape[0]:
            return int(iparm[22])
        return super().negative_pivots(H)


@functools.cache
def _pardiso_template():
    """One pypardiso solver, made once: its constructor finds MKL's mkl_rt by a recursive glob
    of sys.prefix (0.5 s each time, measured 2026-12-13; see :func:`_pardiso_available`, which
    points it at the library first), so later solvers are copies of it."""
    _pardiso_available()
    from pypardiso import PyPardisoSolver

    return PyPardisoSolver(mtype=PardisoSolver.MTYPE)


def _new_pardiso(mtype: int):
    """A fresh pypardiso solver (its own PARDISO handle and iparm) sharing the loaded MKL."""
    ps = copy.copy(_pardiso_template())
    ps.pt = np.zeros_like(ps.pt)
    ps.iparm = np.zeros_like(ps.iparm)
    ps.perm = np.zeros_like(ps.perm)
    ps.set_matrix_type(mtype)
    return ps


def _pardiso_available() -> bool:
    """Whether pypardiso (MKL PARDISO) imports.  Its import makes a solver whose constructor,
    when ctypes' find_library misses mkl_rt (as in a venv), globs sys.prefix recursively for
    it: 0.45 s of the 1.9 s of `simulate-accordion --resolution coarse` (measured 2026-12-14).
    pypardiso reads the library's path from PYPARDISO_MKL_RT first, so where mkl_rt lies
    directly in sys.prefix's lib folders (pip's mkl wheel puts it in lib/) that is set here,
    unless the user has set it; if pypardiso then fails to load it, the variable is removed
    again and pypardiso's own search tried."""
    import glob
    import os
    import sys

    ours = False
    if "PYPARDISO_MKL_RT" not in os.environ:
        found = sorted(glob.glob(f"{sys.prefix}/[Ll]ib*/*mkl_rt*"), key=len)
        if found:
            os.environ["PYPARDISO_MKL_RT"] = found[0]
            ours = True
    try:
        import pypardiso  # noqa: F401
    except (ImportError, OSError):
        if not ours:
            return False
        del os.environ["PYPARDISO_MKL_RT"]
        for name in [m for m in sys.modules if m == "pypardiso" or m.startswith("pypardiso.")]:
            if sys.modules[name] is not None:  # (None: an import blocked on purpose stays blocked)
                del sys.modules[name]
        try:
            import pypardiso  # noqa: F401,F811
        except (ImportError, OSError):
            return False
    return True


#: the linear solvers simulate() can use (``linear_solver=``)
LINEAR_SOLVERS = {"qdldl": LDLSolver, "cholmod": CholmodSolver, "pardiso": PardisoSolver}


#: 'auto' takes QDLDL below this many free DOFs: PARDISO's fixed cost per call (~0.3 ms)
#: exceeds QDLDL's whole solve there.  Per factorisation + solve (2026-12-13, QDLDL / PARDISO):
#: coarse N=5 (93 DOFs) 0.09 / 0.34 ms, coarse N=13 (213) 0.19 / 0.52, N=3 h=w/1.5 (283)
#: 0.61 / 0.84, N=5 h=w/1.5 (491) 1.23 / 1.20, N=3 medium (567) 1.41 / 1.22, N=7 medium (1403)
#: 4.47 / 2.63 ms.
AUTO_PARDISO_MIN_DOFS = 500


def resolve_linear_solver(name: str, n_dofs: int | None = None) -> str:
    """The solver ``name`` stands for: 'auto' is 'pardiso' where pypardiso (MKL) imports and
    the model has at least AUTO_PARDISO_MIN_DOFS free DOFs (``n_dofs``; None: any size), else
    'qdldl'; other names are returned as given (ValueError if unknown)."""
    if name == "auto":
        if n_dofs is not None and n_dofs < AUTO_PARDISO_MIN_DOFS:
            return "qdldl"  # without importing pypardiso (0.5 s)
        return "pardiso" if _pardiso_available() else "qdldl"
    if name not in LINEAR_SOLVERS:
        raise ValueError(f"linear_solver must be 'auto' or one of {sorted(LINEAR_SOLVERS)}, got {name!r}")
    return name


def newton(
    fun: Callable,
    energy: Callable,
    x0: np.ndarray,
    *,
    gtol: float,
    max_iter: int = 100,
    solve: Callable = superlu_solve,
    max_step: float | Callable | None = None,
    deadline: float | None = None,
    gradient: Callable | None = None,
) -> NewtonResult:
    """Minimise an energy by Newton's method.

    Parameters
    ----------
    fun : callable
        ``fun(x) -> (E, g, H)``: energy, gradient (n,), sparse Hessian (n, n), with any
        fixed DOFs already eliminated (zero gradient, unit rows).
    energy : callable
        ``energy(x) -> E`` (cheaper, for the line search).
    x0 : (n,) float ndarray
    gtol : float
        Converged when ||g||_inf <= gtol.
    max_iter : int
    solve : callable
        ``solve(H, b) -> x``, a sparse direct solver.
    max_step : float or callable, optional
        Largest change of one coordinate per iteration (same unit as x), or
        ``max_step(d) -> factor``: the largest fraction of the step d allowed (capped at 1).
    deadline : float, optional
        ``time.perf_counter()`` value after which the iteration stops (not converged).
    gradient : callable, optional
        ``gradient(x) -> (E, g)``.  Where the step's predicted energy change falls below the
        energy's rounding (alpha |g.d| <= ENERGY_NOISE |E|; near convergence on stiff models)
        and no shift was applied to the Hessian (a shift carries over from an earlier
        iteration while it is above 1e-6, :func:`_descent_direction`), the Armijo test
        compares rounding errors and halves on to a null step; with ``gradient`` the step is
        then the longest of that alpha, alpha/2, ... (RESIDUAL_HALVINGS) that cuts ||g||_inf
        by RESIDUAL_CUT without raising E beyond its noise (:func:`_residual_step`;
        ``history[i]['by_residual']``).  Without it, or when none does, the energy test goes
        on as before.
    """
    x = np.array(x0, float)
    last_shift = 0.0
    history = []
    n_shift = 0
    t_solve = t_eval = 0.0
    t0 = t_start = t_heard = time.perf_counter()
    E, g, H = fun(x)
    t_eval += time.perf_counter() - t0
    res = float(np.max(np.abs(g)))
    for it in range(max_iter + 1):
        if res <= gtol:
            return NewtonResult(x, True, f"converged: |g|_inf = {res:.3g} <= {gtol:.3g}", it, res, E,
                                n_shift, history, t_solve, t_eval)
        if it == max_iter:
            break
        if deadline is not None and time.perf_counter() > deadline:
            return NewtonResult(x, False, f"timeout after {it} iterations, |g|_inf = {res:.3g}", it, res, E,
                                n_shift, history, t_solve, t_eval)
        t0 = time.perf_counter()
        d, shift = _descent_direction(H, g, solve, 0.1 * last_shift)
        last_shift = shift
        t_solve += time.perf_counter() - t0
        n_shift += shift > 0
        capped = 1.0
        if callable(max_step):
            capped = min(1.0, float(max_step(d)))
            d *= capped
        elif max_step is not None:
            big = np.max(np.abs(d))
            if big > max_step:
                capped = max_step / big
                d *= capped
        slope = float(g @ d)
        alpha = 1.0
        t0 = time.perf_counter()
        by_residual = tried_residual = False
        for _ in range(MAX_HALVINGS):
            E_new = energy(x + alpha * d)
            if E_new <= E + ARMIJO_C1 * alpha * slope or abs(E_new - E) <= 1e-15 * abs(E):
                break
            if (gradient is not None and not tried_residual and shift == 0
                    and alpha * abs(slope) <= ENERGY_NOISE * abs(E)):
                # the energy cannot resolve this step: before 2026-12-14 (fifteenth session)
                # the halving went on to a null step, iteration after iteration (coarse N=13
                # l=60 w=14.3 seed 1: 365 iterations at alpha = 2^-25, |g| stuck at 2.04e-6
                # against 1.04e-6, the stage failed after 500 and was split)
                tried_residual = True
                a = _residual_step(gradient, x, d, E, res, alpha)
                if a is not None:
                    alpha, by_residual = a, True
                    break
            alpha *= 0.5
        else:
            t_eval += time.perf_counter() - t0
            return NewtonResult(x, False, f"line search failed at iteration {it}, |g|_inf = {res:.3g}", it,
                                res, E, n_shift, history, t_solve, t_eval)
        x = x + alpha * d
        E, g, H = fun(x)
        t_eval += time.perf_counter() - t0
        res = float(np.max(np.abs(g)))
        history.append({"energy": E, "residual": res, "alpha": alpha, "shift": shift, "capped": capped,
                        "by_residual": by_residual})
        log.debug("  newton %3d  E = %.9g  |g| = %.3e  alpha = %.3g  shift = %.2g",
                  it + 1, E, res, alpha, shift)
        if time.perf_counter() - t_heard > PROGRESS_S:  # a heartbeat on long stages
            t_heard = time.perf_counter()
            log.info("  ... %d Newton iterations, |g|_inf = %.3g (target %.3g), %.0f s in this stage",
                     it + 1, res, gtol, t_heard - t_start)
    return NewtonResult(x, False, f"not converged in {max_iter} iterations, |g|_inf = {res:.3g}", max_iter,
                        res, E, n_shift, history, t_solve, t_eval)


def _residual_step(gradient, x, d, E, res, alpha0):
    """The longest alpha of alpha0, alpha0 / 2, ... (RESIDUAL_HALVINGS of them) whose point
    cuts ||g||_inf to RESIDUAL_CUT ``res`` or less without raising the energy above ``E`` by
    more than RESIDUAL_RISE times its noise; None if none does (a Newton step near a minimum
    cuts the residual quadratically, so the first is the rule there; the energy guard keeps
    it from climbing onto a maximum or a saddle, where ||g|| falls too)."""
    alpha = alpha0
    for _ in range(RESIDUAL_HALVINGS):
        E_new, g_new = gradient(x + alpha * d)
        if (float(np.max(np.abs(g_new))) <= RESIDUAL_CUT * res
                and E_new <= E + RESIDUAL_RISE * ENERGY_NOISE * abs(E)):
            return alpha
        alpha *= 0.5
    return None


def _descent_direction(H, g, solve, shift0=0.0):
    """Newton direction, shifted until it descends; returns (d, shift).

    The first try uses ``shift0`` (a tenth of the previous iteration's shift, as in
    Levenberg-Marquardt damping updates), so an indefinite region costs one or two
    factorisations per iteration rather than a fresh search from zero.
    """
    diag = np.abs(H.diagonal())
    D = None
    shift = shift0 if shift0 > 1e-6 else 0.0
    gn = float(np.linalg.norm(g))
    for _ in range(MAX_SHIFTS):
        if shift and D is None:
            D = sp.diags(np.where(diag > 0, diag, 1.0))
        try:
            d = solve(H + shift * D if shift else H, -g)
        except RuntimeError:  # exactly singular
            d = None
        if d is not None and np.all(np.isfinite(d)):
            dn = float(np.linalg.norm(d))
            # a descent direction; negative curvature along it is left to the line search
            # (requiring d^T H d > 0 as well was measured to stall: shifts grew to 1e5)
            if dn > 0 and float(g @ d) < -1e-12 * gn * dn:
                return d, shift
        shift = 1e-6 if shift == 0 else 10.0 * shift
    return -g / (diag.mean() or 1.0), shift
