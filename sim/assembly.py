"""One elastic energy of a folded sheet on any mesh: membrane + face bending + creases.

E(x) = sum_triangles W_StVK                          (sim.membrane)
     + (1/2) x^T K_b x                               (sim.bending, faces)
     + sum_crease_hinges (K_c/2) (phi - s phi_c)^2, K_c = k |e|   (sim.hinge)
     [+ sum_crease_edges (EA/2L0)(L - L0(1 + s eps))^2: optional, sim.crease_bars]

or, with ``crease_band``, the creases as bands of the plate 2 S0 wide whose stencils carry
the rest curvature s (pi - Psi0) / (2 S0) across them (sim.plate.band_rest_curvature) in
place of the crease hinges (the paper's FEM model of a crease).

* K_b is the quadratic isometric bending model (Bergou et al. 2006) on the vertices inside
  the faces; no calibration constant is needed: a cylinder of curvature c stores
  (B/2) c^2 per area within 0.3% at any angle to the mesh (tests/sim/test_calibration.py).
  The dihedral face hinge of Grinspun et al. (2003), K = B|e|^2/(A1+A2), was measured first
  and rejected: on crossed cells it stored 1.50 (0 deg) to 1.00 (45 deg) x (B/2)c^2.
* A crease of width 2 S0 is lumped into the line of mesh edges on the crease: bending it
  uniformly by dphi stores (B/2)(dphi/2S0)^2 2S0 = (k/2) dphi^2 per unit length with
  k = B/(2 S0) (``Pattern.crease_stiffness``; the paper's S0 = 3t).  A crease hinge replaces
  the face hinge on its edge.  ``k`` may be given directly.
* phi_c = -/+(pi - Psi0) for a mountain/valley (fold angle, valley positive) and s the
  folding progress of that crease family (``sim.protocol``).

Half model: edges on the mirror plane are completed by the mirror image of their opposite
vertex and carry half of their hinge energy.  Rigid motions are removed by fixing six
(full) or three (half) coordinates (``sim.boundary``).  Energies in N mm, lengths mm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ._kernels import scatter_add
from .bending import bending_matrix
from .crease_bars import bar_energy
from .hinge import fold_angle_derivatives, hinge_energy
from .membrane import membrane_energy, rest_shape
from .mesh import BENDING, CENTRAL, TRANSVERSE, Mesh
from .plate import (
    band_rest_curvature,
    boundary_vertices,
    mirror_stencils,
    plate_energy,
    plate_stencils,
    transverse_fold_signs,
)

__all__ = ["Model", "Evaluation", "build_model", "evaluate", "hinge_angles"]

_MIRROR = np.diag([1.0, -1.0, 1.0])
# (12, 9): (x0, x1, x2) -> (x0, x1, x2, mirror(x2)) for the linear part
_P_GHOST = np.zeros((12, 9))
_P_GHOST[:9, :9] = np.eye(9)
_P_GHOST[9:, 6:9] = _MIRROR


@dataclass(frozen=True)
class Model:
    """Everything the energy needs, precomputed once per mesh (frozen).

    Attributes
    ----------
    mesh : Mesh
    E, nu, t : float
        MPa, -, mm.
    B, k : float
        Plate bending modulus (N mm) and crease stiffness per length (N).
    G, area : membrane rest data, see :func:`sim.membrane.rest_shape`.
    creases : (c,) int ndarray
        Indices into ``mesh.hinges`` of the crease hinges, then of the face hinges along
        the free boundary (see ``_boundary_face_hinges``).
    K_hinge, K_ghost : (c,), (g,) float ndarray, N mm
        Crease hinge stiffnesses.
    phi_c_hinge, phi_c_ghost : (c,), (g,) float ndarray, radians
        Fully folded rest angles.
    K_bend : (3n, 3n) CSR matrix, N/mm
        Face bending stiffness (energy (1/2) x^T K x) of crossed-cell (coarse) meshes;
        zero on grid meshes, which use ``plate``.
    K_bend_free : (3n, 3n) CSR matrix
        The same with the fixed rows and columns zeroed (its Hessian contribution).
    plate : (nodes, coef, area) or None
        Kirchhoff plate stencils (sim.plate) of grid ("diagonal") meshes.
    fixed : (f,) int ndarray
        Constrained DOF indices (3 * node + component).
    bars : (nodes (b, 2), L0 (b,), EA (b,), eps (b,), kind (b,)) or None
        Axial bars on the crease edges carrying the thermal folding's strain
        (:mod:`sim.crease_bars`; eps signed, + mountain), None when ``crease_strain`` is 0.
    crease_strain : float
        eps_T of a mountain at full fold (0: creases keep their length).
    band : (rest_central (k, 3), rest_transverse (k, 3), kind (k,)) or None
        The crease-band model (``build_model(crease_band=True)``): the plate stencils' rest
        curvature per crease family at full fold (:func:`sim.plate.band_rest_curvature`) and
        which band each stencil is in; None for line hinges.
    phi_t_hinge : (c,) float ndarray or None
        Band model: the transverse family's share of each hinge's rest angle (the central
        family's is ``phi_c_hinge``); None for line hinges, whose rest angle is all one
        family's (that of their kind).
    phi_t_ghost : (g,) float ndarray or None
        Band model: the transverse family's share of each mirror hinge's rest angle (the
        central family's is ``phi_c_ghost``); None for line hinges.
    plate_mirrored : (k, 9) bool ndarray or None
        Band model on a half model: the plate stencil nodes that enter as their mirror image
        (the mirror plane's stencils, :func:`sim.plate.mirror_stencils`); None otherwise.
    """

    mesh: Mesh
    E: float
    nu: float
    t: float
    B: float
    k: float
    G: np.ndarray
    area: np.ndarray
    creases: np.ndarray
    K_hinge: np.ndarray
    K_ghost: np.ndarray
    phi_c_hinge: np.ndarray
    phi_c_ghost: np.ndarray
    fixed: np.ndarray
    K_bend: sp.csr_matrix
    K_bend_free: sp.csr_matrix
    plate: tuple | None
    _pattern: tuple
    bars: tuple | None = None
    crease_strain: float = 0.0
    band: tuple | None = None
    phi_t_hinge: np.ndarray | None = None
    phi_t_ghost: np.ndarray | None = None
    plate_mirrored: np.ndarray | None = None
    #: index arrays :func:`evaluate` needs at every call (:func:`_evaluation_index`)
    _index: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def n_dofs(self) -> int:
        """Number of unconstrained degrees of freedom."""
        return 3 * self.mesh.n_vertices - len(self.fixed)

    @property
    def is_half(self) -> bool:
        return self.mesh.mirror_y is not None


@dataclass(frozen=True)
class Evaluation:
    """Energy (N mm, by kind), gradient (3n,) and Hessian (3n x 3n CSR) at one state."""

    energy: float
    by_kind: dict
    grad: np.ndarray | None
    hess: sp.csr_matrix | None


def build_model(mesh: Mesh, *, E: float, nu: float, t: float, psi0: float = np.pi / 2,
                S0: float | None = None, k: float | None = None, fixed=(), crease_strain: float = 0.0,
                crease_band: bool = False) -> Model:
    """Precompute stiffnesses, rest angles and the sparsity pattern of a mesh.

    Parameters
    ----------
    mesh : Mesh
    E : float, MPa
    nu : float
    t : float, mm
    psi0 : float, radians
        Rest opening angle of the creases (pi flat).
    S0 : float, mm, optional
        Crease half-width (3 t if None); gives k = B / (2 S0).
    k : float, N, optional
        Crease stiffness per unit length, overrides S0.
    fixed : sequence of int
        Constrained DOF indices.
    crease_strain : float
        Strain along a mountain crease at full fold (a valley's is opposite), reached in
        proportion to the folding progress like the rest angle: the mid-surface strain of
        the paper's thermally folded creases (:func:`sim.crease_bars.thermal_crease_strain`).
        0 (default): no bars.
    crease_band : bool
        Model each crease as a band of the plate 2 S0 wide with the rest curvature (pi -
        Psi0) / (2 S0) across it (the paper's FEM, supplementary materials) instead of a line
        hinge of stiffness k: the plate stencils span the crease lines and carry the rest
        curvature (:func:`sim.plate.band_rest_curvature`); of the line hinges only those
        touching the free boundary keep a stiffness, the dihedral one B |e|^2 / (A1 + A2) of
        the face hinges there, with the rest angle the hinge has in the band's own
        developable fold (:func:`_band_hinge_rest`).  Needs a grid mesh and no ``k`` (the band's stiffness is B
        over its width, k = B / (2 S0) when it bends uniformly); on a half model the mirror
        plane's vertices get stencils with mirrored north nodes (:func:`sim.plate.mirror_stencils`).
    """
    B = E * t**3 / (12.0 * (1.0 - nu**2))
    if crease_band and mesh.pattern is not None:  # the band mesh is aligned with the pattern's S0
        if S0 is not None and not math.isclose(S0, mesh.pattern.S0, rel_tol=1e-12):
            raise ValueError(f"S0 = {S0:.6g} mm is not the pattern's {mesh.pattern.S0:.6g} mm, to which the "
                             "band mesh is aligned")
        S0 = mesh.pattern.S0
    S0 = 3.0 * t if S0 is None else S0
    if crease_band:
        if mesh.cells != "diagonal" or mesh.pattern is None:
            raise ValueError("the crease-band model needs a grid (shell) mesh of a pattern, not coarse")
        if k is not None:
            raise ValueError("the crease-band model takes its stiffness from B and S0: k cannot be set")
    if k is None:
        k = B / (2.0 * S0)
    X = mesh.vertices
    G, area = rest_shape(X, mesh.faces)
    creases = np.flatnonzero(mesh.hinge_kind != BENDING)
    creases = np.concatenate([creases, _boundary_face_hinges(mesh, free_creases=crease_band)])
    h = mesh.hinges[creases]
    elen = np.linalg.norm(X[h[:, 1]] - X[h[:, 0]], axis=1)
    A12 = 0.5 * (np.linalg.norm(np.cross(X[h[:, 1]] - X[h[:, 0]], X[h[:, 2]] - X[h[:, 0]]), axis=1)
                 + np.linalg.norm(np.cross(X[h[:, 0]] - X[h[:, 1]], X[h[:, 3]] - X[h[:, 1]]), axis=1))
    K = np.where(mesh.hinge_kind[creases] == BENDING, B * elen**2 / A12, k * elen)
    gl = np.linalg.norm(X[mesh.ghosts[:, 1]] - X[mesh.ghosts[:, 0]], axis=1)
    Kg = np.where(mesh.ghost_kind == BENDING, 0.0, 0.5 * k * gl)  # half of the mirrored hinge
    fold = np.pi - psi0
    phi_c = -mesh.hinge_sign[creases] * fold
    phi_cg = -mesh.ghost_sign * fold
    phi_t = phi_tg = band = mirrored = None
    if crease_band:
        free = boundary_vertices(mesh, free_only=True)
        K = np.where(free[h].any(axis=1), B * elen**2 / A12, 0.0)  # as _boundary_face_hinges
        phi_c, phi_t = _band_hinge_rest(mesh.pattern, X[h], S0, fold)
        g = mesh.ghosts
        if len(g):  # half of a free-boundary hinge where a mirror edge touches the free edge
            P = np.stack([X[g[:, 0]], X[g[:, 1]], X[g[:, 2]], X[g[:, 2]] @ _MIRROR + [0.0, 2 * mesh.mirror_y, 0.0]], 1)
            A1 = 0.5 * np.linalg.norm(np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]), axis=1)
            Kg = np.where(free[g].any(axis=1), 0.5 * B * gl**2 / (2 * A1), 0.0)
            phi_cg, phi_tg = _band_hinge_rest(mesh.pattern, P, S0, fold)
    fixed = np.asarray(fixed, int)
    if mesh.cells == "diagonal":
        plate = plate_stencils(mesh, across_creases=crease_band)
        if crease_band:
            if mesh.mirror_y is not None:
                mn, mc, ma, mm = mirror_stencils(mesh)
                mirrored = np.vstack([np.zeros(plate[0].shape, bool), mm])
                plate = (np.vstack([plate[0], mn]), np.concatenate([plate[1], mc]), np.concatenate([plate[2], ma]))
            band = band_rest_curvature(mesh, mesh.pattern, plate[0], S0, fold, mirrored)
        Kb = sp.csr_matrix((3 * mesh.n_vertices, 3 * mesh.n_vertices))
    else:
        plate = None
        Kb = bending_matrix(X, mesh.faces, mesh.inside, B)
    keep = np.ones(Kb.shape[0])
    keep[fixed] = 0.0
    Kb_free = (sp.diags(keep) @ Kb @ sp.diags(keep)).tocsr()
    bars = _crease_bars(mesh, E * t * 2.0 * S0, crease_strain) if crease_strain else None
    pattern = _sparsity(mesh, h, fixed, None if plate is None else plate[0], None if bars is None else bars[0],
                        Kb_free)
    index = _evaluation_index(mesh, creases, plate, bars)
    return Model(mesh, E, nu, t, B, float(k), G, area, creases, K, Kg, phi_c.astype(float),
                 phi_cg.astype(float), fixed, Kb, Kb_free, plate, pattern, bars, float(crease_strain), band=band,
                 phi_t_hinge=phi_t, phi_t_ghost=phi_tg, plate_mirrored=mirrored, _index=index)


def _band_profile(u: np.ndarray, centre, S0: float, fold) -> tuple[np.ndarray, np.ndarray]:
    """The developable fold of one band taken alone: the flat coordinate u (mm) across a band
    [centre - S0, centre + S0] bent uniformly by ``fold`` (radians, valley positive: towards +z)
    maps to (U, Z), mm, in closed form (the tangent turns as theta(u) = fold (clip((u - centre +
    S0) / 2 S0, 0, 1) - 1/2), U' = cos theta, Z' = sin theta; U = u and Z = 0 at the centre)."""
    fold = np.broadcast_to(np.asarray(fold, float), np.shape(u))
    d = np.asarray(u, float) - centre
    kappa = fold / (2.0 * S0)
    a = np.clip(d, -S0, S0)  # the part inside the band
    small = np.abs(kappa) < 1e-12
    ks = np.where(small, 1.0, kappa)
    th = kappa * a
    # inside: U = sin(th) / kappa, Z = (1 - cos th) / kappa (about the centre, where theta = 0)
    U_in = np.where(small, a, np.sin(th) / ks)
    Z_in = np.where(small, 0.0, (1.0 - np.cos(th)) / ks)
    rest = d - a  # beyond the band's edge, a straight line at theta = +-fold / 2
    return U_in + rest * np.cos(th), Z_in + rest * np.sin(th)


def _band_hinge_rest(p, P: np.ndarray, S0: float, fold: float) -> tuple[np.ndarray, np.ndarray]:
    """Rest angles (radians, valley positive) of hinges in the crease-band model, by family:
    the fold angle of each hinge where the nearest band of that family, taken alone, has its
    stress-free shape (:func:`_band_profile`; the central band in x, the hinge's transverse
    band in y with its side's mountain or valley), so that a single band's developable fold
    costs these hinges nothing on any grid.  Zero for a hinge outside the bands.  ``p`` the
    pattern, ``P`` (c, 4, 3) the rest positions of each hinge's [v0, v1, v2, v3], mm."""
    from .hinge import fold_angle

    P = np.asarray(P, float)
    xm = P[:, :2, 0].mean(axis=1)
    ym = P[:, :2, 1].mean(axis=1)
    i = np.clip(np.rint(ym / p.w), 1, p.N).astype(int)
    sign = transverse_fold_signs(p)
    st = np.where(xm < 0, sign[i - 1, 0], sign[i - 1, 1])
    out = []
    for axis, centre, f in ((0, np.zeros((len(P), 1)), np.full((len(P), 1), -fold)),
                            (1, (i * p.w)[:, None], (st * fold)[:, None])):
        Q = P.copy()
        U, Z = _band_profile(P[:, :, axis], centre, S0, f)
        Q[:, :, axis], Q[:, :, 2] = centre + U, Z
        phi = fold_angle(Q[:, 0], Q[:, 1], Q[:, 2], Q[:, 3])
        out.append(np.where(np.abs(phi) < 1e-14, 0.0, phi))
    return out[0], out[1]


def _evaluation_index(mesh: Mesh, creases: np.ndarray, plate, bars) -> dict:
    """The index arrays :func:`evaluate` needs at every call, computed once: crease hinge
    nodes, their kinds, the global DOF of every element-gradient entry (in evaluate's
    concatenation order).  Measured on the coarse N=13 l=60 model (219 DOFs, 2026-12-13):
    recomputing them, the ghosts' empty kernel calls and the sparse sum with ``K_bend_free``
    took over half of an order-2 evaluation's 340 us."""
    h = mesh.hinges[creases]
    kinds = mesh.hinge_kind[creases]
    blocks = _dof_blocks(mesh, h, None if plate is None else plate[0], None if bars is None else bars[0])
    return {
        "h": h, "central": kinds == CENTRAL, "bending": np.flatnonzero(kinds == BENDING),
        "c": np.flatnonzero(kinds == CENTRAL), "t": np.flatnonzero(kinds == TRANSVERSE),
        "g_central": mesh.ghost_kind == CENTRAL, "gc": np.flatnonzero(mesh.ghost_kind == CENTRAL),
        "gt": np.flatnonzero(mesh.ghost_kind == TRANSVERSE),
        "dofs": np.concatenate([b.ravel() for b in blocks]),
    }


def _crease_bars(mesh: Mesh, EA: float, eps: float):
    """Bars on every crease edge (hinges and mirror-plane edges, the latter at half EA)."""
    on = mesh.hinge_kind != BENDING
    og = mesh.ghost_kind != BENDING
    nodes = np.concatenate([mesh.hinges[on, :2], mesh.ghosts[og, :2]]).astype(int)
    X = mesh.vertices
    L0 = np.linalg.norm(X[nodes[:, 1]] - X[nodes[:, 0]], axis=1)
    ea = np.concatenate([np.full(on.sum(), EA), np.full(og.sum(), 0.5 * EA)])
    sign = np.concatenate([mesh.hinge_sign[on], mesh.ghost_sign[og]]).astype(float)
    kind = np.concatenate([mesh.hinge_kind[on], mesh.ghost_kind[og]])
    return nodes, L0, ea, eps * sign, kind


def _boundary_face_hinges(mesh: Mesh, free_creases: bool = False) -> np.ndarray:
    """Face hinges touching a free-boundary vertex.

    The bending stencils (sim.bending) leave out boundary vertices, and near a corner an
    inside vertex has two boundary neighbours: one combination of their out-of-plane motions
    would cost nothing (measured: two zero eigenvalues per corner of a plate).  Face edges
    touching the free boundary therefore also get discrete-shell dihedral hinges
    K = B |e|^2 / (A1 + A2) (Grinspun et al. 2003; with (K/2) phi^2 this weight stores
    (B/2) c^2 on a cylinder across a right-triangle grid, research/simulators.md).  This
    stiffens a one-element strip along the free edges, an O(h) error that vanishes under
    refinement.  ``free_creases`` (the crease-band model): a crease vertex on the boundary
    is free too (no crease hinge holds it).
    """
    if free_creases:
        free = boundary_vertices(mesh, free_only=True)
        face = np.flatnonzero(mesh.hinge_kind == BENDING)
        return face[free[mesh.hinges[face]].any(axis=1)]
    free = ~mesh.inside.copy()
    free[mesh.hinges[mesh.hinge_kind != BENDING, :2].ravel()] = False
    free[mesh.ghosts[:, :2].ravel()] = False
    face = np.flatnonzero(mesh.hinge_kind == BENDING)
    h = mesh.hinges[face]
    return face[free[h].any(axis=1)]


def _local_dofs(nodes: np.ndarray) -> np.ndarray:
    return (3 * nodes[:, :, None] + np.arange(3)).reshape(len(nodes), 3 * nodes.shape[1])


def _dof_blocks(mesh: Mesh, hinges: np.ndarray, plate_nodes=None, bar_nodes=None) -> list:
    """Global DOFs of each element's local DOFs, by element kind, in the order evaluate()
    concatenates them: faces, crease hinges, mirror hinges, plate stencils, bars."""
    blocks = [_local_dofs(mesh.faces), _local_dofs(hinges), _local_dofs(mesh.ghosts)]
    if plate_nodes is not None:
        blocks.append(_local_dofs(plate_nodes))
    if bar_nodes is not None:
        blocks.append(_local_dofs(bar_nodes))
    return blocks


def _sparsity(mesh: Mesh, hinges: np.ndarray, fixed: np.ndarray, plate_nodes=None, bar_nodes=None,
              constant=None):
    """CSR pattern of the Hessian and where each element-matrix entry goes in its data.

    ``constant``: a constant sparse matrix (``K_bend_free``) whose entries are added to the
    data at every evaluation; returns (element targets, fixed-diagonal positions, column
    indices, row pointers, nnz, the constant's targets, its values)."""
    ndof = 3 * mesh.n_vertices
    blocks = _dof_blocks(mesh, hinges, plate_nodes, bar_nodes)
    rows = np.concatenate([np.repeat(d, d.shape[1], axis=1).ravel() for d in blocks])
    cols = np.concatenate([np.tile(d, (1, d.shape[1])).ravel() for d in blocks])
    isfixed = np.zeros(ndof, bool)
    isfixed[fixed] = True
    keep = ~(isfixed[rows] | isfixed[cols])
    C = sp.coo_matrix((ndof, ndof)) if constant is None else sp.coo_matrix(constant)
    C.sum_duplicates()
    on = (C.data != 0) & ~(isfixed[C.row] | isfixed[C.col])
    crow, ccol, cval = C.row[on], C.col[on], C.data[on]
    rows = np.concatenate([rows[keep], crow, fixed])
    cols = np.concatenate([cols[keep], ccol, fixed])
    key = rows.astype(np.int64) * ndof + cols
    uniq, inv = np.unique(key, return_inverse=True)
    r = (uniq // ndof).astype(np.int32)
    c = (uniq % ndof).astype(np.int32)
    indptr = np.zeros(ndof + 1, np.int64)
    np.add.at(indptr, r + 1, 1)
    indptr = np.cumsum(indptr)
    inv = inv.ravel()
    nk, nc = int(keep.sum()), len(crow)
    # where each element-matrix entry goes in the CSR data (-1: a fixed row or column)
    target = np.full(len(keep), -1, np.int64)
    target[keep] = inv[:nk]
    return (target, inv[nk + nc:], c, indptr, len(uniq), inv[nk:nk + nc], cval.astype(float))


def hinge_angles(model: Model, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fold angles (radians, valley positive) of the crease hinges and of the mirror hinges."""
    from .hinge import fold_angle

    h, g = model.mesh.hinges[model.creases], model.mesh.ghosts
    phi = fold_angle(x[h[:, 0]], x[h[:, 1]], x[h[:, 2]], x[h[:, 3]])
    phig = fold_angle(x[g[:, 0]], x[g[:, 1]], x[g[:, 2]], _mirror(model, x[g[:, 2]]))
    return phi, phig


def _mirror(model: Model, p: np.ndarray) -> np.ndarray:
    q = p @ _MIRROR
    q[:, 1] += 2.0 * model.mesh.mirror_y if model.mesh.mirror_y is not None else 0.0
    return q


def evaluate(model: Model, x: np.ndarray, s_central: float = 1.0, s_transverse: float = 1.0,
             order: int = 2) -> Evaluation:
    """Energy, gradient and Hessian of the model at positions x.

    Parameters
    ----------
    model : Model
    x : (n, 3) float ndarray, mm
    s_central, s_transverse : float
        Folding progress (0..1) of the central and transverse creases: their rest fold
        angle is s * phi_c.
    order : {0, 1, 2}

    Returns
    -------
    Evaluation
        Gradient and Hessian with the fixed DOFs removed (zero rows/columns, unit
        diagonal scaled to the mean diagonal), so that the Newton step keeps them fixed.
    """
    mesh = model.mesh
    ix = model._index
    x = np.asarray(x, float).reshape(-1, 3)
    em, gm, Hm = membrane_energy(x, mesh.faces, model.G, model.area, model.E, model.nu, model.t, order)
    h = ix["h"]
    scale = np.where(ix["central"], s_central, s_transverse)
    dat = fold_angle_derivatives(x[h[:, 0]], x[h[:, 1]], x[h[:, 2]], x[h[:, 3]], hessian=order >= 2,
                                 gradient=order >= 1)
    if model.phi_t_hinge is None:
        rest = scale * model.phi_c_hinge
    else:  # crease bands: a hinge's rest angle may have both families' shares
        rest = s_central * model.phi_c_hinge + s_transverse * model.phi_t_hinge
    eh, gh, Hh = hinge_energy(dat, model.K_hinge, rest, order)
    g = mesh.ghosts
    if len(g):
        gscale = np.where(ix["g_central"], s_central, s_transverse)
        datg = fold_angle_derivatives(x[g[:, 0]], x[g[:, 1]], x[g[:, 2]], _mirror(model, x[g[:, 2]]),
                                      hessian=order >= 2, gradient=order >= 1)
        grest = (gscale * model.phi_c_ghost if model.phi_t_ghost is None
                 else s_central * model.phi_c_ghost + s_transverse * model.phi_t_ghost)
        eg, gg, Hg = hinge_energy(datg, model.K_ghost, grest, order)
    else:
        eg, gg, Hg = np.zeros(0), np.zeros((0, 9)), np.zeros((0, 9, 9))
    xf = x.ravel()
    Kx = model.K_bend @ xf if model.K_bend.nnz else None
    if model.plate is not None:
        band_rest = None if model.band is None else s_central * model.band[0] + s_transverse * model.band[1]
        ep, gp, Hp = plate_energy(x, *model.plate, model.B, model.nu, order, band_rest, model.plate_mirrored,
                                  mesh.mirror_y or 0.0)
    else:
        ep, gp, Hp = np.zeros(0), np.zeros((0, 27)), np.zeros((0, 27, 27))
    if model.bars is not None:
        bn, L0, EA, eps, bkind = model.bars
        rest = L0 * (1.0 + np.where(bkind == CENTRAL, s_central, s_transverse) * eps)
        eb, gb, Hb = bar_energy(x, bn, L0, EA, rest, order)
    else:
        eb, gb, Hb = np.zeros(0), np.zeros((0, 6)), np.zeros((0, 6, 6))
    if model.band is None:
        ep_face, ep_c, ep_t = float(ep.sum()), 0.0, 0.0
    else:  # the bands' bending is the creases' energy
        bk = model.band[2]
        ep_face, ep_c, ep_t = (float(ep[bk == j].sum()) for j in (0, 1, 2))
    by_kind = {
        "membrane": float(em.sum()),
        "bending": float((0.5 * xf @ Kx if Kx is not None else 0.0) + eh[ix["bending"]].sum() + ep_face),
        "crease_central": float(eh[ix["c"]].sum() + eg[ix["gc"]].sum()) + ep_c,
        "crease_transverse": float(eh[ix["t"]].sum() + eg[ix["gt"]].sum()) + ep_t,
    }
    if model.bars is not None:
        by_kind["crease_stretch"] = float(eb.sum())
    total = float(sum(by_kind.values()))
    if order == 0:
        return Evaluation(total, by_kind, None, None)
    ndof = 3 * mesh.n_vertices
    if len(g):
        gg = gg @ _P_GHOST
    grad = np.bincount(ix["dofs"], weights=np.concatenate([gm.ravel(), gh.ravel(), gg.ravel(), gp.ravel(),
                                                           gb.ravel()]), minlength=ndof)
    if Kx is not None:
        grad += Kx
    grad[model.fixed] = 0.0
    if order == 1:
        return Evaluation(total, by_kind, grad, None)
    if len(g):
        Hg = np.einsum("ai,gab,bj->gij", _P_GHOST, Hg, _P_GHOST)
    target, fixed_pos, cols, indptr, nnz, const_pos, const_val = model._pattern
    data = np.zeros(nnz)
    offset = 0
    for block in (Hm, Hh, Hg, Hp, Hb):
        offset = scatter_add(data, target, np.ascontiguousarray(block, float).reshape(-1), offset)
    if len(model.fixed):
        # unit rows for the fixed DOFs, scaled like the rest of the matrix
        data[fixed_pos] = float(np.mean(np.abs(data))) or 1.0
    data[const_pos] += const_val  # K_bend_free, a constant part of the pattern
    H = sp.csr_matrix((data, cols, indptr), shape=(ndof, ndof))
    return Evaluation(total, by_kind, grad, H)
