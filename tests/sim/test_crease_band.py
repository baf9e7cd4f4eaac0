"""The crease-band model (``build_model(crease_band=True)``): a crease is a band of the plate
2 S0 wide with the rest curvature (pi - Psi0) / (2 S0) across it, as in the paper's FEM.

Analytic checks: finite differences of the gradient and Hessian with the rest curvature on;
the flat band stores (k/2) (pi - Psi0)^2 per unit length, k = B / (2 S0), the line hinge's
energy (exactly on a grid whose dual cells end at the band's edges); a strip with one band
folds to the rest angle between its flat wings with (nearly) no energy left, the same way
as the line hinge; the band model refuses what it cannot model."""

import numpy as np
import pytest

from accordion.pattern import Pattern
from sim.assembly import build_model, evaluate
from sim.boundary import rigid_constraints
from sim.hinge import fold_angle
from sim.mesh import accordion_mesh, build_mesh
from sim.plate import band_rest_curvature, plate_energy, plate_stencils

from ._strips import check_derivatives, solve


def _band_strip(h_frac=5, half_width=3.0, length=2.0, t=0.1):
    """A strip |x| <= half_width, 0 <= y <= length with one mountain crease along x = 0 (the
    central crease of a pattern whose transverse creases lie beyond the strip), uniform
    spacing h = 2 S0 / h_frac with a node on x = 0: for an odd h_frac the dual cells of the
    h_frac nodes in the band end exactly at x = +-S0 (h_frac h / 2 = S0)."""
    p = Pattern(N=1, l=half_width, w=10.0, t=t)
    h = 2 * p.S0 / h_frac
    n = int(round(half_width / h))
    xs = h * np.arange(-n, n + 1)
    ys = np.linspace(0.0, length, int(round(length / h)) + 1)
    return p, build_mesh(xs, ys, p, cells="diagonal")


def test_fd_gradient_and_hessian_with_the_bands_rest_curvature():
    p = Pattern(N=3, l=4.0, w=3.0, t=0.1)
    mesh = accordion_mesh(p, h_mm=1.0, holes=True)
    fixed = rigid_constraints(mesh, p.l)
    model = build_model(mesh, E=p.E, nu=p.nu, t=p.t, psi0=p.psi0, fixed=fixed, crease_band=True)
    assert model.band is not None and (model.band[2] == 1).any() and (model.band[2] == 2).any()
    rng = np.random.default_rng(7)
    x = mesh.vertices + rng.normal(scale=0.05, size=mesh.vertices.shape)
    check_derivatives(model, x, 0.7, 0.4, rng)
    # the progress scales each family's rest curvature and rest angles: unfolded, the bands
    # are plain plate and the free-boundary hinges straight
    e0 = evaluate(model, x, 0.0, 0.0, 0)
    plain, _, _ = plate_energy(x, *model.plate, model.B, model.nu, 0)
    ph = fold_angle(*(x[model.mesh.hinges[model.creases][:, j]] for j in range(4)))
    hinges = 0.5 * model.K_hinge * ph**2
    assert e0.energy - e0.by_kind["membrane"] == pytest.approx(plain.sum() + hinges.sum(), rel=1e-12)
    # and at (1, 0) only the central family is folded
    e10 = evaluate(model, x, 1.0, 0.0, 0)
    rest = model.band[0]
    folded, _, _ = plate_energy(x, *model.plate, model.B, model.nu, 0, rest)
    hinges = 0.5 * model.K_hinge * (ph - model.phi_c_hinge) ** 2
    assert e10.energy - e10.by_kind["membrane"] == pytest.approx(folded.sum() + hinges.sum(), rel=1e-12)


@pytest.mark.parametrize("h_frac", [3, 5, 9])
def test_flat_band_stores_the_line_hinges_energy(h_frac):
    """Unfolded (x flat) at full progress the band stores (B/2) kappa0^2 2 S0 L = (k/2) fold^2
    L: the quadrature of the rest curvature is exact when the dual cells end at +-S0."""
    p, mesh = _band_strip(h_frac)
    model = build_model(mesh, E=p.E, nu=p.nu, t=p.t, psi0=p.psi0, crease_band=True)
    rc, rt, kind = model.band
    assert not rt.any()  # no transverse crease in the strip
    nodes, coef, area = model.plate
    ys = mesh.vertices[nodes[:, 0], 1]
    # the stencils' rows (interior y) cover L = length - h in y
    L = np.ptp(ys) + np.diff(np.unique(ys)).mean()
    k = model.B / (2 * p.S0)
    fold = np.pi - p.psi0
    e, _, _ = plate_energy(mesh.vertices, nodes, coef, area, model.B, model.nu, 0, rc)
    assert e[kind == 1].sum() == pytest.approx(0.5 * k * fold**2 * L, rel=1e-12)
    assert e[kind == 0].sum() == 0.0
    # what evaluate() books as the central crease's: these and the free-boundary hinges of the
    # band's ends (their rows have no stencil), which hold it at a share of a row's energy
    ev = evaluate(model, mesh.vertices, 1.0, 1.0, 0)
    assert 0 < ev.by_kind["crease_central"] - e.sum() < 0.5 * k * fold**2 * 2 * (ys.min())
    # sum of II0 across the band: the fold, exactly
    row = ys == ys[0]
    h = np.diff(np.unique(mesh.vertices[nodes[row, 0], 0])).mean()
    assert rc[row, 0].sum() * h == pytest.approx(-fold, rel=1e-12)


@pytest.mark.parametrize("band, h_frac, left", [(False, 5, 1e-9), (True, 5, 2e-3), (True, 15, 2e-4)])
def test_strip_with_one_band_folds_to_its_rest_angle(band, h_frac, left):
    """Free strip, one mountain crease: its flat wings end at the rest opening angle Psi0 and
    the energy left is a small share ``left`` of the unfolded one (the band's curvature is
    developable: a stress-free shape exists, which the line hinge reaches exactly and the band
    to the stencils' O(h^2): measured 1.2e-3, 3.7e-4, 1.4e-4 of it at h = 2 S0 / 5, / 9, / 15,
    most of it in the rows next to the strip's free ends)."""
    p, mesh = _band_strip(h_frac, half_width=2.0, length=1.2)
    X = mesh.vertices
    mid = np.argmin(np.abs(X[:, 0]) + np.abs(X[:, 1] - 0.6))
    fixed = np.array([3 * mid, 3 * mid + 1, 3 * mid + 2, 3 * (mid + 1) + 1, 3 * (mid + 1) + 2,
                      3 * mid + 3 * len(mesh.xs) + 2])
    model = build_model(mesh, E=p.E, nu=p.nu, t=p.t, psi0=p.psi0, fixed=fixed, crease_band=band)
    e_flat = evaluate(model, X, 1.0, 1.0, 0).energy
    x, res = solve(model, X, stages=(0.25, 0.5, 0.75, 1.0), gtol=1e-9, max_iter=400)
    assert evaluate(model, x, 1.0, 1.0, 0).energy < left * e_flat
    wing = [np.abs(X[:, 0] - side * 1.8) < 0.25 for side in (-1, 1)]
    normals = []
    for sel in wing:
        q = x[sel] - x[sel].mean(axis=0)
        normals.append(np.linalg.svd(q)[2][2])
    opening = np.pi - np.arccos(abs(normals[0] @ normals[1]))
    # the stencil's second difference on an arc turning by theta per cell is low by theta^2/12
    theta = (np.pi - p.psi0) / h_frac if band else 0.0
    assert abs(opening - p.psi0) <= 1.5 * (np.pi - p.psi0) * theta**2 / 12 + np.radians(0.02)
    # a mountain: the crease line stands above both wings, on the side of the initial normal
    assert x[np.abs(X[:, 0]) < 1e-12, 2].mean() > max(x[sel, 2].mean() for sel in wing)


def test_fd_gradient_and_hessian_of_the_half_models_mirror_stencils():
    p = Pattern(N=3, l=4.0, w=3.0, t=0.1)
    mesh = accordion_mesh(p, h_mm=1.0, holes=True, half=True, band=True)
    fixed = rigid_constraints(mesh, p.l)
    model = build_model(mesh, E=p.E, nu=p.nu, t=p.t, psi0=p.psi0, fixed=fixed, crease_band=True)
    assert model.plate_mirrored is not None and model.plate_mirrored.any()
    rng = np.random.default_rng(11)
    x = mesh.vertices + rng.normal(scale=0.05, size=mesh.vertices.shape)
    x.ravel()[fixed] = mesh.vertices.ravel()[fixed]
    check_derivatives(model, x, 0.7, 0.4, rng)


def test_half_band_model_holds_half_of_the_full_models_energy_in_mirror_symmetric_states():
    """A state of the full model that is mirror symmetric about the middle crease: the half
    model's energy (mirror stencils at half area, mirror hinges at half stiffness) is half of
    the full model's, for every kind, to rounding."""
    p = Pattern(N=3, l=4.0, w=3.0, t=0.1)
    full = accordion_mesh(p, h_mm=1.0, holes=True, band=True)
    half = accordion_mesh(p, h_mm=1.0, holes=True, half=True, band=True)
    mf = build_model(full, E=p.E, nu=p.nu, t=p.t, psi0=p.psi0, crease_band=True)
    mh = build_model(half, E=p.E, nu=p.nu, t=p.t, psi0=p.psi0, crease_band=True)
    m = half.mirror_y
    rng = np.random.default_rng(2)
    X = full.vertices
    xf = X.copy()
    lower = X[:, 1] <= m + 1e-9
    bump = rng.normal(scale=0.05, size=X.shape)
    xf[lower] += bump[lower]
    xf[np.abs(X[:, 1] - m) < 1e-9, 1] = m  # on the plane: y stays
    # the upper half is the mirror image of the lower one
    key = {(round(a, 9), round(b, 9)): i for i, (a, b) in enumerate(X[:, :2])}
    for i in np.flatnonzero(~lower):
        j = key[(round(X[i, 0], 9), round(2 * m - X[i, 1], 9))]
        xf[i] = xf[j] * [1, -1, 1] + [0, 2 * m, 0]
    hkey = {(round(a, 9), round(b, 9)): i for i, (a, b) in enumerate(half.vertices[:, :2])}
    xh = np.array([xf[key[(round(a, 9), round(b, 9))]] for a, b in half.vertices[:, :2]])
    assert len(hkey) == len(xh)
    ef, eh = evaluate(mf, xf, 0.8, 0.6, 0), evaluate(mh, xh, 0.8, 0.6, 0)
    for kind in ef.by_kind:
        assert eh.by_kind[kind] == pytest.approx(0.5 * ef.by_kind[kind], rel=1e-9, abs=1e-12), kind


def test_band_model_refusals():
    p = Pattern(N=3, l=4.0, w=3.0, t=0.1)
    with pytest.raises(ValueError, match="coarse"):
        build_model(accordion_mesh(p, "coarse"), E=p.E, nu=p.nu, t=p.t, crease_band=True)
    with pytest.raises(ValueError, match="k cannot"):
        build_model(accordion_mesh(p, h_mm=1.0), E=p.E, nu=p.nu, t=p.t, k=0.01, crease_band=True)


def test_band_stencils_span_the_crease_lines_and_the_rest_curvature_has_the_hinges_signs():
    p = Pattern(N=3, l=4.0, w=3.0, t=0.1)
    mesh = accordion_mesh(p, h_mm=1.0, holes=True)
    nodes, _, _ = plate_stencils(mesh, across_creases=True)
    c = nodes[:, 0]
    on_central = np.abs(mesh.vertices[c, 0]) < 1e-12
    assert on_central.any() and not (mesh.inside[c[on_central]]).any()
    assert len(nodes) > len(plate_stencils(mesh)[0])
    rc, rt, kind = band_rest_curvature(mesh, p, nodes, p.S0, np.pi - p.psi0)
    assert (rc[on_central, 0] < 0).all()  # the central crease is a mountain
    X = mesh.vertices[c]
    for i in range(1, p.N + 1):
        for side, sel in (("left", X[:, 0] < -p.S0), ("right", X[:, 0] > p.S0)):
            on = sel & (np.abs(X[:, 1] - i * p.w) < 1e-12)
            want = 1.0 if p.transverse_assignment(i, side) == "V" else -1.0
            assert on.any() and (np.sign(rt[on, 1]) == want).all()


def test_band_mesh_aligns_every_dual_cell_with_the_bands():
    """accordion_mesh(band=True): every stencil's dual cell is wholly in a band or wholly out
    (shares 0 or 1), across the central crease and every transverse one, so the flat band's
    energy is the line hinge's on the pattern's own mesh too."""
    p = Pattern(N=3, l=4.0, w=3.0, t=0.1)
    mesh = accordion_mesh(p, h_mm=1.0, band=True)
    nodes, _, _ = plate_stencils(mesh, across_creases=True)
    rc, rt, kind = band_rest_curvature(mesh, p, nodes, p.S0, 1.0)
    kappa = 1.0 / (2 * p.S0)
    for r in (np.abs(rc[:, 0]), np.abs(rt[:, 1])):
        share = r / kappa
        assert np.allclose(share * (1 - share), 0.0, atol=1e-9)
    # across every band the spacing is uniform and at most the asked h_min = h / 3, and the
    # mid point between the last node inside and the first outside is at S0
    for lines, centres in ((mesh.xs, [0.0]), (mesh.ys, p.w * np.arange(1, p.N + 1))):
        for c in centres:
            inside = np.sort(lines[np.abs(lines - c) <= p.S0 + 1e-12])
            d = np.diff(inside)
            assert len(d) >= 2 and d.max() <= 1.0 / 3 + 1e-12 and np.ptp(d) < 1e-12
            beyond = lines[lines > inside[-1] + 1e-12].min()
            assert 0.5 * (inside[-1] + beyond) == pytest.approx(c + p.S0, abs=1e-12)


@pytest.mark.parametrize("half", [False, True])
def test_band_psi_edge_reads_the_folded_bands_opening_angle(half):
    """A state where each transverse band has its stress-free fold (the flat sheet mapped by
    the band's profile in y, sim.assembly._band_profile): Psi_edge is Psi0 at both free edges,
    in the full model and in the half model, whose only crease is its mirror crease."""
    from sim.assembly import _band_profile
    from sim.observables import psi_edge
    from sim.simulate import make_model

    p = Pattern(N=1, l=4.0, w=3.0, t=0.1, psi0=np.radians(120.0))
    model = make_model(p, h_mm=1.0, holes=True, crease_band=True, half=half)
    assert model.is_half == half
    X = model.mesh.vertices
    x = X.copy()
    for side, sel in (("left", X[:, 0] < 0), ("right", X[:, 0] >= 0)):
        f = (1.0 if p.transverse_assignment(1, side) == "V" else -1.0) * (np.pi - p.psi0)
        U, Z = _band_profile(X[sel, 1], p.w, p.S0, f)
        x[sel, 1], x[sel, 2] = p.w + U, Z

    class State:
        pass

    state = State()
    state.model, state.mesh, state.pattern, state.x = model, model.mesh, p, x
    out = psi_edge(state)
    np.testing.assert_allclose(out["psi_edge_deg"]["1"], [120.0, 120.0], atol=1e-9)
    assert out["psi_edge_dev2_deg2"] == pytest.approx(0.0, abs=1e-15)
