"""Whole folding runs on small patterns (kept small: the suite must stay fast)."""

import math
import sys

import numpy as np
import pytest

from accordion.pattern import Pattern
from sim.observables import full_sheet, measure_R, psi_edge
from sim.simulate import simulate


@pytest.fixture(scope="module")
def pair():
    p = Pattern(N=3, l=12.0, w=10.0)
    return p, simulate(p, h_mm=5.0, half=True), simulate(p, h_mm=5.0, half=False)


def test_half_and_full_model_agree(pair):
    _, half, full = pair
    assert half.success and full.success
    R_half, R_full = measure_R(half)[0].R, measure_R(full)[0].R
    # issue 3: within 1%; measured agreement ~1e-9 on this pattern
    assert R_half == pytest.approx(R_full, rel=0.01)
    assert half.energy["total"] == pytest.approx(full.energy["total"], rel=0.01)


def test_central_crease_curves_and_creases_fold(pair):
    p, half, _ = pair
    m, pts = measure_R(half)
    assert m.success and np.isfinite(m.R) and m.R > 0
    pe = psi_edge(half)
    assert len(pe["psi_edge_deg"]) == p.N
    vals = np.array(list(pe["psi_edge_deg"].values())).ravel()
    assert np.all((vals > 45) & (vals < 135))  # folded, near the 90 deg rest angle


def test_whole_sheet_from_half_model(pair):
    p, half, full = pair
    x, X, faces, _ = full_sheet(half)
    assert len(x) == len(full.x)
    assert X[:, 1].max() == pytest.approx((p.N + 1) * p.w)


def test_stable_symmetric_state_stays_a_half_model(pair):
    _, half, _ = pair
    assert half.model.is_half
    assert half.symmetry["checked_stages"] == 10 and not half.symmetry["broken"]
    assert half.symmetry["last_check"]["negative_pivots"] == 0 and "skipped" not in half.symmetry
    assert half.stability == {"checked_stages": 10, "final_below_threshold": 0}


def test_the_final_saddle_count_is_the_last_stage_s(pair, monkeypatch):
    """After the last stage the count of eigenvalues below the saddle threshold comes from
    that stage's check when it counted at the returned state (one LDL^T factorisation fewer
    per run); it equals a fresh count there."""
    import sim.simulate  # noqa: F401  (the module, for its global eigenvalues_below)
    from sim.assembly import evaluate

    module = sys.modules["sim.simulate"]
    p, half, _ = pair
    calls = []
    counter = module.eigenvalues_below

    def counting(H, threshold, new_solver=None):
        calls.append(H.shape[0])
        return counter(H, threshold, new_solver) if new_solver is not None else counter(H, threshold)

    monkeypatch.setattr(module, "eigenvalues_below", counting)
    res = simulate(p, h_mm=5.0, half=True, mirror_check=False)
    assert res.success and res.saddle_escapes == 0
    # one count per stage's check and none after: the state the last check counted is final
    assert len(calls) == res.stability["checked_stages"] == 10
    fresh = counter(evaluate(res.model, res.x, 1.0, 1.0).hess, module._saddle_threshold(res.model)[0])
    assert res.stability["final_below_threshold"] == fresh == 0
    # the same state as the fixture's run with the mirror check (which keeps this stable state)
    assert np.array_equal(res.x, half.x)


def test_checks_too_large_to_run_are_recorded_and_warned(pair):
    """Above ``max_dofs_stability`` the saddle test and the mirror check do not run (the
    CLI's medium --holes on the paper's N=13 l=60 w=14.3: 24k DOFs in the half model, 48k in
    the full one, whose symmetric state turned out a saddle, docs/sim.md): the result says
    which was skipped and simulate-accordion warns, instead of an unchecked state passing for
    a checked one."""
    from sim.cli import _unchecked

    p, half, _ = pair
    n = half.model.n_dofs
    only_saddles = simulate(p, h_mm=5.0, half=True, max_dofs_stability=n)  # the full model (2n) is too large
    assert only_saddles.stability == {"checked_stages": 10, "final_below_threshold": 0}
    assert only_saddles.symmetry["checked_stages"] == 0 and str(2 * n) in only_saddles.symmetry["skipped"]
    (w,) = _unchecked(only_saddles)
    assert "mirror symmetry was not tested" in w
    neither = simulate(p, h_mm=5.0, half=True, max_dofs_stability=n - 1)
    assert neither.stability["checked_stages"] == 0 and str(n) in neither.stability["skipped"]
    assert "final_below_threshold" not in neither.stability
    assert len(_unchecked(neither)) == 2
    assert _unchecked(half) == []
    import dataclasses

    saddle = dataclasses.replace(half, stability={"checked_stages": 10, "final_below_threshold": 4})
    (w,) = _unchecked(saddle)
    assert "saddle" in w and "4 eigenvalue" in w
    unknown = dataclasses.replace(half, stability={"checked_stages": 10, "final_below_threshold": -1})
    (w,) = _unchecked(unknown)
    assert "could not be told" in w
    # the same equilibrium either way (this state is stable)
    assert np.allclose(neither.x, half.x, atol=1e-9)


def test_symmetric_saddle_is_left_in_the_full_model():
    """N=5 l=30 w=14.3 at Psi0 = 140 deg (h = w/1.5): measured 2026-12-12, the half model's
    symmetric state at 60%/60% has negative pivots (and a negative lowest eigenvalue) in the
    full model; folding on there ends in a state of lower energy than the strict half model's,
    and that state is not mirror-symmetric."""
    from scipy.spatial import cKDTree

    p = Pattern.from_mm_deg(5, 30.0, 14.3, psi0_deg=140.0)
    auto = simulate(p, h_mm=14.3 / 1.5)
    strict = simulate(p, h_mm=14.3 / 1.5, mirror_check=False)
    assert auto.success and strict.success
    assert strict.model.is_half and strict.symmetry is None
    assert not auto.model.is_half and auto.symmetry["broken"]
    assert auto.symmetry["negative_pivots"] > 0
    assert auto.symmetry["lowest_eigenvalue_full_N_per_mm"] < auto.symmetry["threshold_N_per_mm"] < 0
    assert auto.energy["total"] < strict.energy["total"]
    # mirror asymmetry of the kept state: best orthogonal map between nodes and their images
    X, x = auto.mesh.vertices, auto.x
    ym = 0.5 * (p.N + 1) * p.w
    dist, j = cKDTree(X[:, :2]).query(np.column_stack([X[:, 0], 2 * ym - X[:, 1]]))
    P, Q = x - x.mean(0), x[j] - x[j].mean(0)
    U, _, Vt = np.linalg.svd(P.T @ Q)
    rms = np.sqrt(np.mean(np.sum((Q - P @ (U @ Vt)) ** 2, axis=1)))
    assert np.all(dist < 1e-9) and rms > 0.05  # mm; a symmetric state maps onto itself (~1e-9)
    # the final count of eigenvalues below the saddle threshold is the inertia of the final
    # state's Hessian, whether the last stage's check counted it or it was counted afresh
    from sim.assembly import evaluate
    from sim.newton import LINEAR_SOLVERS
    from sim.simulate import _saddle_threshold, eigenvalues_below

    for res in (auto, strict):
        fresh = eigenvalues_below(evaluate(res.model, res.x, 1.0, 1.0).hess, _saddle_threshold(res.model)[0],
                                  LINEAR_SOLVERS[res.linear_solver])
        assert res.stability["final_below_threshold"] == fresh


def test_every_newton_solve_is_counted(monkeypatch):
    """``newton_iterations``, the stages' ``nit`` and the solver and evaluation times add up
    every Newton solve the run did: on N=5 l=30 w=14.3 Psi0=140 deg at h = w/1.5 the mirror
    check pushes the symmetric saddle both ways in the full model, and the stages' saddle
    tests escape too.  Before 2026-12-14 (fifteenth session) the discarded sign of every push,
    the first of a stage's two escapes and the escapes' times were not counted."""
    import sim.simulate  # noqa: F401  (the module, for its global _solve_stage)

    module = sys.modules["sim.simulate"]
    done = []
    solve_stage = module._solve_stage

    def recording(*args, **kwargs):
        r = solve_stage(*args, **kwargs)
        done.append(r)
        return r

    monkeypatch.setattr(module, "_solve_stage", recording)
    p = Pattern.from_mm_deg(5, 30.0, 14.3, psi0_deg=140.0)
    res = simulate(p, h_mm=14.3 / 1.5)
    assert res.success and res.symmetry["broken"]
    pushes = 2 * res.saddle_escapes  # every escape and the mirror switch solve both signs
    assert len(done) >= len(res.stages) + pushes
    assert res.newton_iterations == sum(r.nit for r in done) == sum(s["nit"] for s in res.stages)
    assert res.t_solve == pytest.approx(sum(r.t_solve for r in done), rel=1e-12)
    assert res.t_eval == pytest.approx(sum(r.t_eval for r in done), rel=1e-12)
    # the stability tests' time is apart from Newton's, and the parts fit in the wall time
    assert res.t_stability > 0
    assert res.t_solve + res.t_eval + res.t_stability < res.elapsed


def test_steps_judged_by_the_residual_cut_it_and_keep_the_energy(monkeypatch):
    """On the coarse model of the paper's N=13 l=60 w=14.3 some Newton steps near
    convergence lower the energy by less than its rounding and are judged by the residual
    (sim.newton.ENERGY_NOISE).  Each such step must cut ||g||_inf by RESIDUAL_CUT against the
    iterate before it (for a solve's first step: its start) and leave the energy within
    RESIDUAL_RISE times its noise, and the folding must end converged.  Whether the case
    arises depends on the arithmetic's rounding (seed 1 needed it in one virtual environment
    and not in another, 2026-12-14), so seeds 0-4 are folded until one needs it; where none
    does the test is skipped, not passed."""
    import importlib

    import sim.simulate  # noqa: F401  (the module, for its global newton)

    module = sys.modules["sim.simulate"]
    nm = importlib.import_module("sim.newton")
    runs = []
    newton = module.newton

    def recording(fun, energy, x0, **kwargs):
        E0, g0, _ = fun(x0)
        r = newton(fun, energy, x0, **kwargs)
        runs.append([{"energy": E0, "residual": float(np.max(np.abs(g0)))}, *r.history])
        return r

    monkeypatch.setattr(module, "newton", recording)
    judged = 0
    for seed in range(5):
        runs.clear()
        res = simulate(Pattern(N=13, l=60.0, w=14.3), "coarse", seed=seed)
        assert res.success
        for history in runs:
            for before, step in zip(history, history[1:], strict=False):
                if step["by_residual"]:
                    judged += 1
                    assert step["residual"] <= nm.RESIDUAL_CUT * before["residual"] * (1 + 1e-9)
                    noise = nm.RESIDUAL_RISE * nm.ENERGY_NOISE * abs(before["energy"])
                    assert step["energy"] <= before["energy"] + noise
        if judged:
            break
    if not judged:
        pytest.skip("no step of seeds 0-4 needed the residual rule with this arithmetic's rounding")


def test_cholmod_folds_to_the_same_equilibrium_as_qdldl(pair):
    # a pattern with one equilibrium near the protocol's path: the solvers differ by rounding only
    pytest.importorskip("cvxopt")
    p, half, _ = pair
    res = simulate(p, h_mm=5.0, half=True, linear_solver="cholmod")
    assert res.success
    assert measure_R(res)[0].R == pytest.approx(measure_R(half)[0].R, rel=1e-6)
    assert res.energy["total"] == pytest.approx(half.energy["total"], rel=1e-9)


def test_pardiso_folds_to_the_same_equilibrium_as_qdldl(pair):
    # MKL PARDISO (the default where it imports) against QDLDL on a pattern with one
    # equilibrium near the protocol's path: rounding apart, the same state
    pytest.importorskip("pypardiso")
    p, half, _ = pair
    res = simulate(p, h_mm=5.0, half=True, linear_solver="pardiso")
    ref = simulate(p, h_mm=5.0, half=True, linear_solver="qdldl")
    assert res.success and res.linear_solver == "pardiso" and ref.linear_solver == "qdldl"
    assert measure_R(res)[0].R == pytest.approx(measure_R(ref)[0].R, rel=1e-6)
    assert res.energy["total"] == pytest.approx(ref.energy["total"], rel=1e-9)


def test_an_unknown_linear_solver_is_refused():
    with pytest.raises(ValueError, match="linear_solver"):
        simulate(Pattern(N=3, l=12.0, w=10.0), h_mm=5.0, linear_solver="mumps")


@pytest.mark.parametrize("lam", [0.5, 2.0])
def test_geometrically_similar_sheets_fold_to_similar_shapes(pair, lam):
    """Dimensional analysis: scaling l, w, t (so S0 = 3t and k = B / 2S0), the mesh and the
    imperfection by lam scales every energy term by lam^3 (membrane E t eps^2 A, bending
    E t^3 kappa^2 A, creases k psi^2 L), so the equilibrium is the same shape lam times larger:
    R by lam, energy by lam^3.  An absolute length or tolerance hidden anywhere in the mesh, the
    model or the solver's path (step caps, mirror-plane tests, stopping rules) breaks it.
    Measured 2026-12-14 on N=3 l=12 w=10 t=0.3, lam = 0.5 and 2: positions equal to 1e-14 mm at
    h = w/2 and w/1.5, to 1e-13 mm with holes at (r/3, w/3), the same Newton iterations."""
    p, half, _ = pair
    q = Pattern(N=3, l=lam * p.l, w=lam * p.w, t=lam * p.t)
    res = simulate(q, h_mm=lam * 5.0, half=True, imperfection=lam * 1e-3)
    assert res.success
    assert len(res.x) == len(half.x) and res.newton_iterations == half.newton_iterations
    np.testing.assert_allclose(res.x / lam, half.x, rtol=0, atol=1e-9 * p.l)
    assert measure_R(res)[0].R / lam == pytest.approx(measure_R(half)[0].R, rel=1e-9)
    assert res.energy["total"] / lam**3 == pytest.approx(half.energy["total"], rel=1e-9)


def test_stiffer_material_folds_to_the_same_shape(pair):
    """Without loads every energy term is proportional to E: the shape does not depend on it
    (of the material constants only nu shapes the sheet), the energy scales with it."""
    p, half, _ = pair
    q = Pattern(N=3, l=p.l, w=p.w, t=p.t, E=7.0 * p.E)
    res = simulate(q, h_mm=5.0, half=True)
    assert res.success
    np.testing.assert_allclose(res.x, half.x, rtol=0, atol=1e-9 * p.l)
    assert res.energy["total"] == pytest.approx(7.0 * half.energy["total"], rel=1e-9)


def _known_spectrum(lam=None):
    """(H, Q, lam): a 40 x 40 sparse symmetric H = Q diag(lam) Q^T (Q a seeded random
    orthogonal basis); by default four eigenvalues below zero and two soft positive ones
    nearer zero than any of them (as on the N=13 l=60 w=14.3 holes state: +3.3e-7 nearest
    zero, four below -0.1 N/mm)."""
    import scipy.sparse as sp

    if lam is None:
        lam = np.concatenate([[-0.31, -0.2, -0.15, -0.12, 3.3e-7, 5.6e-7], np.linspace(1.0, 50.0, 34)])
    Q = np.linalg.qr(np.random.default_rng(5).normal(size=(40, 40)))[0]
    return sp.csr_matrix((Q * lam) @ Q.T), Q, lam


@pytest.mark.parametrize("solver", ["qdldl", "pardiso"])
def test_eigenvalues_below_counts_by_inertia(solver):
    """A symmetric matrix with known eigenvalues (a random orthogonal basis): the count below
    each threshold is exact - including where a soft positive eigenvalue lies nearer zero than
    the negative ones, which is what the search for the eigenvalue nearest zero missed (the
    N=13 l=60 w=14.3 holes state: +3.3e-7 nearest zero, four below -0.1 N/mm)."""

    from sim.newton import LINEAR_SOLVERS
    from sim.simulate import eigenvalues_below

    if solver == "pardiso":
        pytest.importorskip("pypardiso")
    H, Q, lam = _known_spectrum()
    new = LINEAR_SOLVERS[solver]
    for thr, want in ((0.0, 4), (-1.5e-5, 4), (-0.13, 3), (-0.25, 1), (-1.0, 0), (1e-6, 6), (10.0, 6 + 7)):
        assert eigenvalues_below(H, thr, new) == want, thr


@pytest.mark.parametrize("solver", ["qdldl", "pardiso"])
def test_lowest_below_finds_a_saddle_a_soft_mode_hides(solver):
    """The same known spectrum: the eigenvalue nearest zero is the soft +3.3e-7 (what the
    search before 2026-12-14 returned, and so took the saddle for a minimum), while
    lowest_below brackets the lowest by inertia and returns -0.31 with its eigenvector; with
    no eigenvalue below the threshold it returns none and asks no eigen-solve; where the
    nearest-zero eigenvalue is itself below the threshold it is returned as before."""

    from sim.newton import LINEAR_SOLVERS
    from sim.simulate import _eig_nearest, lowest_below

    if solver == "pardiso":
        pytest.importorskip("pypardiso")
    new = LINEAR_SOLVERS[solver]
    H, Q, lam = _known_spectrum()
    assert _eig_nearest(H, None, new)[0] == pytest.approx(3.3e-7, rel=1e-3)
    low, v, n = lowest_below(H, -1.5e-5, new)
    assert n == 4
    assert low == pytest.approx(-0.31, rel=1e-8)
    assert abs(v @ Q[:, 0]) == pytest.approx(1.0, abs=1e-8)
    assert v[np.argmax(np.abs(v))] > 0
    assert lowest_below(H, -0.5, new)[1:] == (None, 0)
    # no soft mode: the eigenvalue nearest zero is the lowest negative one, found directly
    lam2 = lam.copy()
    lam2[4:6] = [0.5, 0.7]
    H2, _, _ = _known_spectrum(lam2)
    low2, v2, n2 = lowest_below(H2, -1.5e-5, new)
    assert (n2, low2) == (4, pytest.approx(-0.12, rel=1e-8))
    assert abs(v2 @ Q[:, 3]) == pytest.approx(1.0, abs=1e-8)
    with pytest.raises(ValueError):
        lowest_below(H, 0.0, new)


def test_lowest_below_brackets_when_the_nearest_zero_solve_fails(monkeypatch):
    """ARPACK failing on the eigenvalue nearest zero (returned as (nan, None)) while the
    inertia counts eigenvalues below the threshold: the bracket still finds the lowest."""

    import sim.simulate  # noqa: F401

    mod = sys.modules["sim.simulate"]
    H, Q, lam = _known_spectrum()
    real, calls = mod._eig_nearest, []

    def failing_first(H_, sigma, new_solver=None):
        calls.append(sigma)
        return (math.nan, None) if len(calls) == 1 else real(H_, sigma, new_solver)

    monkeypatch.setattr(mod, "_eig_nearest", failing_first)
    low, v, n = mod.lowest_below(H, -1.5e-5)
    assert n == 4 and len(calls) == 2
    assert low == pytest.approx(-0.31, rel=1e-8)
