"""The Newton solver's linear algebra: sim.newton's LDLSolver, CholmodSolver and PardisoSolver
against dense solves."""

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


def test_steps_the_energy_cannot_resolve_are_judged_by_the_residual():
    """E = 1 + |x|^2 / 2 + rounding-sized noise (1e-13, as an energy summed over many
    elements carries) with the exact gradient, from a start whose Newton step lowers E by
    ~5e-15: the Armijo test compares noise.  With ``gradient`` the step is judged by
    ||g||_inf (ENERGY_NOISE) and one Newton step converges; without it the line search
    halves to nothing (the stagnation seen on the coarse model before 2026-12-14: 365
    iterations at alpha = 2^-25 on N=13 l=60 w=14.3 seed 1)."""
    n = 20
    rng = np.random.default_rng(3)
    x0 = rng.uniform(-1e-7, 1e-7, n)

    def energy(x):
        return 1.0 + 0.5 * x @ x + 1e-13 * np.sin(1e9 * x.sum() + 1.0)

    def fun(x):
        return energy(x), x.copy(), sp.identity(n, format="csr")

    res = newton(fun, energy, x0, gtol=1e-12, max_iter=20, solve=LDLSolver(),
                 gradient=lambda x: (energy(x), x.copy()))
    assert res.success and res.nit == 1 and res.history[0]["by_residual"]
    assert np.max(np.abs(res.x)) <= 1e-12
    old = newton(fun, energy, x0, gtol=1e-12, max_iter=20, solve=LDLSolver())
    assert not old.success
    # a gradient that never falls leaves the energy test to go on exactly as without one
    stuck = newton(fun, energy, x0, gtol=1e-12, max_iter=20, solve=LDLSolver(),
                   gradient=lambda x: (energy(x), np.full(n, 1.0)))
    assert not stuck.success and not any(h["by_residual"] for h in stuck.history)
    np.testing.assert_array_equal(stuck.x, old.x)
    assert [h["alpha"] for h in stuck.history] == [h["alpha"] for h in old.history]


def test_the_residual_rule_stays_off_where_the_energy_resolves_the_step(monkeypatch):
    """E = sqrt(1 + |x|^2) from |x| = 2: the full Newton step overshoots to |x| = 8 and fails
    the Armijo test by ~6, far above the energy's rounding, so the line search halves by the
    energy alone: the gradient is never asked for.  With ENERGY_NOISE = inf (every step
    "unresolved") it is asked: the test tells the two apart."""
    import importlib

    mod = importlib.import_module("sim.newton")
    n = 4

    def energy(x):
        return float(np.sqrt(1.0 + x @ x))

    def fun(x):
        e = energy(x)
        return e, x / e, sp.csr_matrix(np.eye(n) / e - np.outer(x, x) / e**3)

    def run():
        asked = []

        def gradient(x):
            asked.append(1)
            return energy(x), x / energy(x)

        x0 = np.full(n, 1.0)
        return newton(fun, energy, x0, gtol=1e-10, max_iter=50, solve=LDLSolver(), gradient=gradient), asked

    res, asked = run()
    assert res.success and res.history[0]["alpha"] < 1.0  # the overshoot was halved
    assert not asked and not any(h["by_residual"] for h in res.history)
    monkeypatch.setattr(mod, "ENERGY_NOISE", np.inf)
    _, asked = run()
    assert asked


def test_the_residual_rule_is_off_for_shifted_steps(monkeypatch):
    """A shifted Newton direction is not a Newton step and its residual need not fall
    quadratically: the rule is for steps taken with no shift.  The noisy quadratic of the
    test above, with every direction reported as shifted, ends as without the rule."""
    import importlib

    mod = importlib.import_module("sim.newton")
    real = mod._descent_direction
    monkeypatch.setattr(mod, "_descent_direction", lambda H, g, solve, shift0=0.0: (real(H, g, solve)[0], 1e-3))
    n = 20
    x0 = np.random.default_rng(3).uniform(-1e-7, 1e-7, n)

    def energy(x):
        return 1.0 + 0.5 * x @ x + 1e-13 * np.sin(1e9 * x.sum() + 1.0)

    def fun(x):
        return energy(x), x.copy(), sp.identity(n, format="csr")

    asked = []
    res = newton(fun, energy, x0, gtol=1e-12, max_iter=20, solve=LDLSolver(),
                 gradient=lambda x: asked.append(1) or (energy(x), x.copy()))
    assert not res.success and not asked


def test_the_residual_rule_does_not_climb_onto_a_maximum(monkeypatch):
    """E(x) = 1 + 4e-13 x^2 + 1e-6 exp(-x^2 / 0.05^2) from x = 1: the Newton step of the
    nearly flat outer quadratic (its energy change 4e-13, below the noise) lands on the top
    of the bump at x = 0, where g = 0.  ||g|| falls there, so a residual test alone would
    "converge" onto the maximum; the energy guard (RESIDUAL_RISE) turns it down and the
    solve ends at one of the true minima beside the bump, with an energy no higher than
    the start's."""
    import importlib

    mod = importlib.import_module("sim.newton")
    a, b, s2 = 4e-13, 1e-6, 0.05**2

    def energy(x):
        return float(1.0 + a * x[0] ** 2 + b * np.exp(-x[0] ** 2 / s2))

    def grad(x):
        return np.array([2 * a * x[0] - 2 * b * x[0] / s2 * np.exp(-x[0] ** 2 / s2)])

    def fun(x):
        e = np.exp(-x[0] ** 2 / s2)
        h = 2 * a - 2 * b / s2 * e + 4 * b * x[0] ** 2 / s2**2 * e
        return energy(x), grad(x), sp.csr_matrix([[h]])

    def run():
        return newton(fun, energy, np.array([1.0]), gtol=1e-22, max_iter=60, solve=LDLSolver(),
                      gradient=lambda x: (energy(x), grad(x)))

    res = run()
    assert res.history[0]["by_residual"] and res.history[0]["alpha"] < 1.0
    assert abs(res.x[0]) > 0.1 and energy(res.x) <= energy(np.array([1.0]))
    assert abs(grad(res.x)[0]) <= 1e-18
    monkeypatch.setattr(mod, "RESIDUAL_RISE", np.inf)
    unguarded = run()
    assert abs(unguarded.x[0]) < 1e-6  # the maximum: what the guard prevents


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


def _pardiso():
    import pytest

    pytest.importorskip("pypardiso")
    from sim.newton import PardisoSolver

    return PardisoSolver()


def test_pardiso_matches_a_dense_solve_reuses_its_analysis_and_solves_indefinite_systems(monkeypatch):
    solve = _pardiso()
    rng = np.random.default_rng(3)
    A = _spd(300, rng)
    b = rng.normal(size=300)
    np.testing.assert_allclose(solve(A, b), np.linalg.solve(A.toarray(), b), rtol=1e-9, atol=1e-12)
    handle = solve._ps
    # same pattern, new values, indefinite: PARDISO's Bunch-Kaufman LDL^T solves it itself
    # (the QDLDL / SuperLU fallback would raise here), with the analysis kept
    def no_fallback(self, H, b):
        raise AssertionError("fell back to QDLDL")

    monkeypatch.setattr(LDLSolver, "__call__", no_fallback)
    A2 = A.copy()
    A2.data *= 0.7
    A2.setdiag(A2.diagonal() - 0.3)
    assert np.linalg.eigvalsh(A2.toarray()).min() < 0
    np.testing.assert_allclose(solve(A2, b), np.linalg.solve(A2.toarray(), b), rtol=1e-8, atol=1e-10)
    assert solve._ps is handle
    # a new pattern: a new analysis
    A3 = _spd(300, np.random.default_rng(4))
    np.testing.assert_allclose(solve(A3, b), np.linalg.solve(A3.toarray(), b), rtol=1e-9, atol=1e-12)
    assert solve._ps is not handle


def test_pardiso_hands_a_perturbed_pivot_to_ldl_and_counts_negative_eigenvalues():
    # the zero-pivot matrix of test_ldl_falls_back_when_a_pivot_vanishes: solved exactly
    A = sp.csr_matrix((np.array([0.0, 1.0, 1.0, 0.0, 2.0, 2.0, 5.0]),
                       np.array([0, 1, 0, 1, 2, 1, 2]), np.array([0, 2, 5, 7])), shape=(3, 3))
    b = np.array([1.0, 2.0, 3.0])
    np.testing.assert_allclose(_pardiso()(A, b), np.linalg.solve(A.toarray(), b), atol=1e-12)
    rng = np.random.default_rng(1)
    Q, _ = np.linalg.qr(rng.normal(size=(40, 40)))
    lam = np.r_[-3.0, -0.5, -1e-3, rng.uniform(0.1, 5.0, 37)]
    assert _pardiso().negative_pivots(sp.csr_matrix(Q @ np.diag(lam) @ Q.T)) == 3
    assert _pardiso().negative_pivots(sp.csr_matrix(Q @ np.diag(np.abs(lam)) @ Q.T)) == 0
    # singular (a zero eigenvalue): PARDISO perturbs a pivot, so the count is QDLDL's or -1
    S = sp.csr_matrix(Q @ np.diag(np.r_[0.0, -1.0, rng.uniform(0.1, 5.0, 38)]) @ Q.T)
    assert _pardiso().negative_pivots(S) == LDLSolver().negative_pivots(S)


def test_pardiso_gives_the_same_bits_in_every_run():
    """Two threads in CNR mode: 16 fresh solvers give identical solutions of an indefinite
    system.  With free threading (PardisoSolver.CNR_THREADS = 0) this matrix's solutions took one
    of two bit patterns, both in each of three runs of 16 (2026-12-13)."""
    rng = np.random.default_rng(5)
    m = 60  # a 60 x 60 grid, 2 coupled DOFs per node: 7200 DOFs, 14 negative eigenvalues
    T = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(m, m))
    lap = sp.kron(T, sp.identity(m)) + sp.kron(sp.identity(m), T)
    A = sp.kron(lap, np.ones((2, 2)) + np.eye(2))
    A = sp.csr_matrix(A - 0.05 * sp.identity(A.shape[0]) + sp.diags(rng.uniform(0.0, 1e-3, A.shape[0])))
    b = rng.normal(size=A.shape[0])
    x = [_pardiso()(A, b) for _ in range(16)]
    assert np.linalg.norm(A @ x[0] - b) <= 1e-12 * np.linalg.norm(b)
    assert all(np.array_equal(x[0], xi) for xi in x[1:])
    # one thread running (sweep-accordion's workers) computes the same bits
    one = _pardiso()
    one.THREADS = 1
    assert np.array_equal(one(A, b), x[0])
    # inertia: the unperturbed matrix's eigenvalues are c (l_i + l_j) - 0.05 with c = 1, 3 and
    # l_k = 2 - 2 cos(k pi / (m + 1)); none lies within the diagonal's 1e-3 of zero (Weyl)
    lk = 2.0 - 2.0 * np.cos(np.arange(1, m + 1) * np.pi / (m + 1))
    mu = np.concatenate([c * (lk[:, None] + lk[None, :]).ravel() - 0.05 for c in (1.0, 3.0)])
    assert np.min(np.abs(mu)) > 2e-3
    assert _pardiso().negative_pivots(A) == int(np.sum(mu < 0))
