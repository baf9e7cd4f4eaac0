"""Small analytic test structures: strips with and without a crease along x = 0."""

from dataclasses import replace

import numpy as np

from sim.assembly import build_model, evaluate
from sim.mesh import CENTRAL, build_mesh
from sim.newton import newton

E, NU, T = 4000.0, 0.4, 0.1
B = E * T**3 / (12 * (1 - NU**2))


def strip(xs, ys, crease=False):
    """Mesh of the grid; with ``crease`` the edges on x = 0 form a mountain crease."""
    mesh = build_mesh(xs, ys, cells="diagonal")
    if not crease:
        return mesh
    X = mesh.vertices
    h = mesh.hinges
    on = (np.abs(X[h[:, 0], 0]) < 1e-12) & (np.abs(X[h[:, 1], 0]) < 1e-12)
    kind = np.where(on, CENTRAL, mesh.hinge_kind)
    sign = np.where(on, 1, mesh.hinge_sign)
    inside = mesh.inside.copy()
    inside[h[on, :2].ravel()] = False
    return replace(mesh, hinge_kind=kind, hinge_sign=sign, hinge_crease=np.where(on, 0, -1), inside=inside)


def nodes_at(mesh, x=None, y=None):
    X = mesh.vertices
    sel = np.ones(len(X), bool)
    if x is not None:
        sel &= np.abs(X[:, 0] - x) < 1e-9
    if y is not None:
        sel &= np.abs(X[:, 1] - y) < 1e-9
    return np.flatnonzero(sel)


def dofs(nodes, comps=(0, 1, 2)):
    return np.array([3 * n + c for n in nodes for c in comps], int)


def solve(model, x0, s=1.0, force=None, stages=(1.0,), gtol=1e-7, max_iter=200):
    """Static equilibrium under dead loads ``force`` (3n,) N, rest angles s * stage."""
    x = np.asarray(x0, float).ravel().copy()
    f = np.zeros_like(x) if force is None else np.asarray(force, float).ravel().copy()
    f[model.fixed] = 0.0
    res = None
    for st in stages:
        def fun(v, st=st):
            ev = evaluate(model, v.reshape(-1, 3), s * st, s * st, 2)
            return ev.energy - f @ v, ev.grad - f, ev.hess

        def energy(v, st=st):
            return evaluate(model, v.reshape(-1, 3), s * st, s * st, 0).energy - f @ v

        res = newton(fun, energy, x, gtol=gtol, max_iter=max_iter)
        assert res.success, res.message
        x = res.x
    return x.reshape(-1, 3), res


def model_of(mesh, fixed, psi0=np.pi / 2, k=None):
    return build_model(mesh, E=E, nu=NU, t=T, psi0=psi0, k=k, fixed=fixed)


def check_derivatives(model, x, s_central, s_transverse, rng, eps=1e-6):
    """Central differences along a random direction (fixed DOFs held): the directional
    derivative of the energy against the gradient (rel 1e-6) and of the gradient against the
    Hessian (1e-6 of its largest entry)."""
    import pytest

    v = rng.normal(size=x.shape)
    v.ravel()[model.fixed] = 0
    ev = evaluate(model, x, s_central, s_transverse)
    ep = evaluate(model, x + eps * v, s_central, s_transverse)
    em = evaluate(model, x - eps * v, s_central, s_transverse)
    assert (ep.energy - em.energy) / (2 * eps) == pytest.approx(ev.grad @ v.ravel(), rel=1e-6)
    Hv = ev.hess @ v.ravel()
    np.testing.assert_allclose((ep.grad - em.grad) / (2 * eps), Hv, atol=1e-6 * np.abs(Hv).max())
    return ev
