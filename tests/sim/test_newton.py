"""The Newton solver's linear algebra: sim.newton.LDLSolver against dense solves."""

import numpy as np
import scipy.sparse as sp

from sim.newton import LDLSolver, newton


def _spd(n, rng, density=0.05):
    A = sp.random(n, n, density=density, random_state=rng)
    return sp.csr_matrix(A @ A.T + sp.identity(n) * 0.1)


def test_ldl_matches_a_dense_solve_and_reuses_its_analysis():
    rng = np.random.default_rng(0)
    A = _spd(300, rng)
    b = rng.normal(size=300)
    solve = LDLSolver()
    x = solve(A, b)
    np.testing.assert_allclose(x, np.linalg.solve(A.toarray(), b), rtol=1e-9, atol=1e-12)
    first = solve._solver
    # same pattern, new values, now indefinite (LDL^T needs no definiteness)
    A2 = A.copy()
    A2.data *= 0.7
    A2.setdiag(A2.diagonal() - 0.3)
    assert np.array_equal(A2.indices, A.indices)
    assert np.linalg.eigvalsh(A2.toarray()).min() < 0
    x2 = solve(A2, b)
    assert solve._solver is first  # numeric refactorisation only
    np.testing.assert_allclose(x2, np.linalg.solve(A2.toarray(), b), rtol=1e-8, atol=1e-10)


def test_ldl_falls_back_when_a_pivot_vanishes():
    # nonsingular but with a zero (stored) first pivot: LDL^T without pivoting cannot
    # factor it, SuperLU with pivoting can
    A = sp.csr_matrix((np.array([0.0, 1.0, 1.0, 0.0, 2.0, 2.0, 5.0]),
                       np.array([0, 1, 0, 1, 2, 1, 2]), np.array([0, 2, 5, 7])), shape=(3, 3))
    b = np.array([1.0, 2.0, 3.0])
    assert A.nnz == 7  # the zero diagonal entry is stored
    x = LDLSolver()(A, b)
    np.testing.assert_allclose(x, np.linalg.solve(A.toarray(), b), atol=1e-12)


def test_newton_with_ldl_minimises_a_quartic_to_the_stated_tolerance():
    # E = sum (x_i^2 - 1)^2 / 4 + coupling; minimum from a start near x = 1
    n = 50
    C = sp.diags([np.full(n - 1, -0.1), np.full(n, 0.2), np.full(n - 1, -0.1)], [-1, 0, 1]).tocsr()

    def fun(x):
        E = 0.25 * np.sum((x**2 - 1) ** 2) + 0.5 * x @ (C @ x)
        g = x * (x**2 - 1) + C @ x
        H = sp.diags(3 * x**2 - 1) + C
        return E, g, sp.csr_matrix(H)

    res = newton(fun, lambda x: fun(x)[0], np.full(n, 1.3), gtol=1e-10, max_iter=50, solve=LDLSolver())
    assert res.success and res.residual_norm <= 1e-10
    assert np.max(np.abs(fun(res.x)[1])) <= 1e-10


def test_negative_pivots_count_the_negative_eigenvalues():
    rng = np.random.default_rng(1)
    Q, _ = np.linalg.qr(rng.normal(size=(40, 40)))
    lam = np.r_[-3.0, -0.5, -1e-3, rng.uniform(0.1, 5.0, 37)]
    A = sp.csr_matrix(Q @ np.diag(lam) @ Q.T)
    assert LDLSolver().negative_pivots(A) == 3
    assert LDLSolver().negative_pivots(sp.csr_matrix(Q @ np.diag(np.abs(lam)) @ Q.T)) == 0


def test_long_solves_report_progress(caplog, monkeypatch):
    """A stage can run for minutes without a line on stderr (N=13 l=60 w=14.3 --holes: over
    5 min, 2026-12-13); newton() logs a heartbeat every PROGRESS_S seconds.  With it at 0, each
    iteration of a quartic's minimisation (Newton converges linearly there) reports."""
    import importlib
    import logging

    mod = importlib.import_module("sim.newton")
    monkeypatch.setattr(mod, "PROGRESS_S", 0.0)

    def fun(x):
        return 0.25 * float(np.sum(x**4)), x**3, sp.diags(3 * x**2 + 1e-12).tocsr()

    with caplog.at_level(logging.INFO, logger="creaselab.sim"):
        res = newton(fun, lambda x: fun(x)[0], np.array([1.0, -2.0]), gtol=1e-6, max_iter=200)
    assert res.success and res.nit > 5
    beats = [r.getMessage() for r in caplog.records if "Newton iterations" in r.getMessage()]
    assert len(beats) == res.nit and beats[-1].startswith(f"  ... {res.nit} Newton iterations")


def test_a_callable_step_cap_scales_each_step():
    """max_step may be a function of the step (sim.simulate._max_step on holes meshes: every
    edge's relative displacement); its factor, capped at 1, scales each Newton step."""
    def fun(x):
        return 0.5 * float(x @ x), x.copy(), sp.identity(len(x), format="csr")

    seen = []

    def cap(d):
        seen.append(float(np.max(np.abs(d))))
        return 0.5 if seen[-1] > 0.1 else 7.0

    x0 = np.array([1.0, -2.0, 0.5])
    res = newton(fun, lambda x: fun(x)[0], x0, gtol=1e-12, max_iter=100, max_step=cap)
    assert res.success
    caps = [h["capped"] for h in res.history]
    # a quadratic: the full Newton step would finish in one; halved steps until |d| <= 0.1
    assert caps[:4] == [0.5] * 4 and caps[-1] == 1.0
    np.testing.assert_allclose(res.x, 0.0, atol=1e-12)


def test_cholmod_matches_a_dense_solve_and_hands_indefinite_systems_to_ldl():
    import pytest

    pytest.importorskip("cvxopt")
    from sim.newton import CholmodSolver

    rng = np.random.default_rng(1)
    A = _spd(300, rng)
    b = rng.normal(size=300)
    solve = CholmodSolver()
    np.testing.assert_allclose(solve(A, b), np.linalg.solve(A.toarray(), b), rtol=1e-9, atol=1e-12)
    symbolic = solve._chol[4]
    # same pattern, new values: the symbolic analysis is kept and the new values are used
    A1 = A.copy()
    A1.data *= 2.0
    np.testing.assert_allclose(solve(A1, b), np.linalg.solve(A1.toarray(), b), rtol=1e-9, atol=1e-12)
    assert solve._chol[4] is symbolic
    # indefinite: Cholesky fails, LDL^T solves it
    A2 = A.copy()
    A2.setdiag(A2.diagonal() - 0.3)
    assert np.linalg.eigvalsh(A2.toarray()).min() < 0
    np.testing.assert_allclose(solve(A2, b), np.linalg.solve(A2.toarray(), b), rtol=1e-8, atol=1e-10)
    # a new pattern: a new analysis
    A3 = _spd(300, np.random.default_rng(2))
    np.testing.assert_allclose(solve(A3, b), np.linalg.solve(A3.toarray(), b), rtol=1e-9, atol=1e-12)
    assert solve._chol[4] is not symbolic
