"""The model against analytic mechanics (issue 3): rest angle, end moments, Euler load."""

import math

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from sim.assembly import evaluate, hinge_angles

from ._strips import NU, B, E, T, dofs, model_of, nodes_at, solve, strip


def test_single_crease_relaxes_exactly_to_its_rest_angle():
    xs = np.linspace(-4, 4, 9)
    ys = np.linspace(0, 6, 7)
    mesh = strip(xs, ys, crease=True)
    a, b, c = nodes_at(mesh, 0, 0)[0], nodes_at(mesh, 0, 6)[0], nodes_at(mesh, 4, 0)[0]
    fixed = np.concatenate([dofs([a]), dofs([b], (0, 2)), dofs([c], (2,))])
    model = model_of(mesh, fixed, psi0=math.radians(90))
    x, res = solve(model, mesh.vertices, stages=(0.25, 0.5, 0.75, 1.0))
    phi, _ = hinge_angles(model, x)
    phi = phi[model.mesh.hinge_kind[model.creases] > 0]
    # a straight crease folds isometrically: no frustration, so exactly the rest angle
    np.testing.assert_allclose(phi, -math.pi / 2, atol=1e-6)  # mountain: fold angle -(pi - Psi0)
    ev = evaluate(model, x, 1, 1, 0)
    assert ev.energy < 1e-12


def _clamped_strip(crease, length=10.0, width=6.0, h=0.5):
    xs = np.arange(-length, length + 1e-9, h) if crease else np.arange(0, length + 1e-9, h)
    ys = np.arange(0, width + 1e-9, h)
    mesh = strip(xs, ys, crease=crease)
    x0 = xs[0]
    clamp = np.concatenate([nodes_at(mesh, x0), nodes_at(mesh, xs[1])])
    return mesh, xs, ys, dofs(clamp)


def test_crease_hinge_under_end_moment_rotates_M_over_k():
    mesh, xs, ys, fixed = _clamped_strip(True, length=6.0, width=4.0)
    k = 0.5  # N, set directly
    model = model_of(mesh, fixed, psi0=math.pi, k=k)  # rest fold angle 0
    m = 1e-4 * k  # moment per unit length, N mm/mm: expected rotation 1e-4 rad
    # a couple on the free end: +F at the last column, -F at the one before
    end, before = nodes_at(mesh, xs[-1]), nodes_at(mesh, xs[-2])
    d = xs[-1] - xs[-2]
    width = ys[-1] - ys[0]
    f = np.zeros(3 * mesh.n_vertices)
    trib = np.full(len(end), (ys[1] - ys[0]))
    trib[[0, -1]] *= 0.5  # tributary widths
    f[3 * end + 2] = m * trib / d
    f[3 * before + 2] = -m * trib / d
    assert (f[3 * end + 2].sum() * d) == pytest.approx(m * width)
    x, _ = solve(model, mesh.vertices, force=f)
    phi, _ = hinge_angles(model, x)
    phi = phi[model.mesh.hinge_kind[model.creases] > 0]
    # the moment transmitted through the crease is m (statics); dphi = m / k, linear regime
    assert np.median(np.abs(phi)) == pytest.approx(m / k, rel=0.02)


def test_plate_strip_under_end_moment_bends_with_curvature_M_over_B():
    mesh, xs, ys, fixed = _clamped_strip(False, length=10.0, width=20.0, h=0.5)
    model = model_of(mesh, fixed)
    m = 1e-5 * B  # curvature 1e-5 /mm: deflections << t, linear plate theory
    end, before = nodes_at(mesh, xs[-1]), nodes_at(mesh, xs[-2])
    d = xs[-1] - xs[-2]
    trib = np.full(len(end), ys[1] - ys[0])
    trib[[0, -1]] *= 0.5
    f = np.zeros(3 * mesh.n_vertices)
    f[3 * end + 2] = m * trib / d
    f[3 * before + 2] = -m * trib / d
    x, _ = solve(model, mesh.vertices, force=f)
    mid = nodes_at(mesh, y=ys[len(ys) // 2])
    X = mesh.vertices[mid]
    sel = (X[:, 0] > 2) & (X[:, 0] < xs[-1] - 2)
    c = np.polyfit(X[sel, 0], x[mid][sel, 2], 2)[0] * 2
    # a wide plate strip (cylindrical bending) has curvature m / B, B = E t^3 / 12(1 - nu^2);
    # a narrow beam would give m / (E t^3 / 12) = (1 - nu^2) m / B, 16% less.
    assert c == pytest.approx(m / B, rel=0.03)


def test_compressed_strip_buckles_at_the_euler_load():
    L, width, h = 20.0, 4.0, 0.5
    xs = np.arange(0, L + 1e-9, h)
    ys = np.arange(0, width + 1e-9, h)
    mesh = strip(xs, ys)
    left, right = nodes_at(mesh, 0.0), nodes_at(mesh, L)
    corner = nodes_at(mesh, 0.0, 0.0)
    fixed = np.unique(np.concatenate([dofs(left, (0, 2)), dofs(right, (0, 2)), dofs(corner, (1,))]))
    model = model_of(mesh, fixed)
    eps_c = math.pi**2 * B / (E * T * L**2)  # pinned-pinned wide column: P = pi^2 B / L^2 per width

    def lowest(eps):
        # uniform uniaxial compression (free lateral expansion), the pre-buckling state
        x = mesh.vertices * [1 - eps, 1 + NU * eps, 1]
        H = evaluate(model, x, 0, 0, 2).hess
        return spla.eigsh(H, k=1, sigma=-1e-9, which="LM")[0][0]

    l1, l2 = lowest(0.5 * eps_c), lowest(1.5 * eps_c)
    assert l1 > 0 > l2
    eps_star = 0.5 * eps_c + (1.5 - 0.5) * eps_c * l1 / (l1 - l2)  # lowest eigenvalue ~ linear in load
    assert eps_star == pytest.approx(eps_c, rel=0.03)


def test_saddle_is_detected_and_left():
    """A strip compressed to 3x the Euler strain and kept flat is a saddle: the stability
    check finds the negative eigenvalue and the solver leaves it for the buckled state,
    whose amplitude matches the elastica."""
    from sim.simulate import _escape_saddles, lowest_mode

    L, width, h = 20.0, 4.0, 0.5
    xs = np.arange(0, L + 1e-9, h)
    ys = np.arange(0, width + 1e-9, h)
    mesh = strip(xs, ys)
    left, right = nodes_at(mesh, 0.0), nodes_at(mesh, L)
    corner = nodes_at(mesh, 0.0, 0.0)
    fixed = np.unique(np.concatenate([dofs(left, (0, 2)), dofs(right, (0, 2)), dofs(corner, (1,))]))
    model = model_of(mesh, fixed)
    eps = 3 * math.pi**2 * B / (E * T * L**2)
    x = mesh.vertices * [1 - eps, 1 + NU * eps, 1]  # flat, symmetric: an equilibrium
    lam, v = lowest_mode(model, x, (0.0, 0.0))
    assert lam < 0
    # the same mode, sign included, whatever ARPACK ran before (its own random start made
    # the escape, and so the state reached, differ between runs until 2026-12-12)
    import scipy.sparse.linalg as spla

    spla.eigsh(evaluate(model, x, 0, 0).hess, k=2, sigma=0.0)
    assert np.array_equal(lowest_mode(model, x, (0.0, 0.0))[1], v)
    assert v[np.argmax(np.abs(v))] > 0
    # the shifted Hessian factored once by PARDISO: the same eigenpair; with QDLDL the
    # Lanczos keeps ARPACK's SuperLU, bit for bit (QDLDL's states are generated truth)
    from sim.newton import LDLSolver, _pardiso_available

    assert np.array_equal(lowest_mode(model, x, (0.0, 0.0), LDLSolver)[1], v)
    if _pardiso_available():
        from sim.newton import PardisoSolver

        lam_s, v_s = lowest_mode(model, x, (0.0, 0.0), PardisoSolver)
        assert lam_s == pytest.approx(lam, rel=1e-8)
        np.testing.assert_allclose(v_s, v, atol=1e-8)
    e_flat = evaluate(model, x, 0, 0, 0).energy
    x2, res, n, counted, done, t_check = _escape_saddles(model, x, (0.0, 0.0), gtol=1e-9, max_iter=200,
                                                         max_step=1.0, deadline=None)
    assert n >= 1 and res.success and t_check > 0
    # every solve it did is handed back for the run's counts: both signs of each push, the
    # kept one among them
    assert len(done) == 2 * n and any(r is res for r in done[-2:])
    assert evaluate(model, x2, 0, 0, 0).energy < e_flat
    # the count it returns is the inertia at the state it returns (None: not counted there,
    # only after the last escape allowed)
    from sim.simulate import _saddle_threshold, eigenvalues_below

    assert counted is not None or n == 2
    if counted is not None:
        assert counted == eigenvalues_below(evaluate(model, x2, 0, 0).hess, _saddle_threshold(model)[0]) == 0
    # with one escape allowed the state it reaches is not counted again: no count is returned
    x1, res1, n1, counted1, *_ = _escape_saddles(model, x, (0.0, 0.0), gtol=1e-9, max_iter=200, max_step=1.0,
                                                deadline=None, max_escapes=1)
    assert n1 == 1 and res1.success and counted1 is None
    # post-buckling (small-amplitude elastica): the membrane strain stays at eps_c and the
    # rest of the shortening, (eps - eps_c) L = (pi A / L)^2 L / 4, is taken by the sine
    # mode: A = (2 L / pi) sqrt(eps - eps_c).  Measured 1.5% above (nonlinear terms, mesh).
    eps_c = eps / 3
    assert np.abs(x2[:, 2]).max() == pytest.approx(2 * L / math.pi * math.sqrt(eps - eps_c), rel=0.05)
    assert lowest_mode(model, x2, (0.0, 0.0))[0] > -1e-9
