"""What the paper measures on an equilibrium shape, computed from the shape alone.

* R: the central crease (its mesh nodes, ordered) -> SVD plane -> circle fit, through the
  shared :func:`accordion.measure.measure_crease` (also vertices, turning angles, Eq. 1).
* Psi_edge: opening angle pi - |phi| of every transverse crease on its last mesh edge at the
  free edge, and mean (Psi_edge - Psi0)^2 (paper Fig. 5b).
* eta(s) (paper Eq. 4): along the face next to the middle transverse crease, the angle
  d phi between the deformed images of the initially parallel lines x = s and x = s + ds
  (segments across the face, from one transverse crease to the next), eta = w dphi / ds.
* H per vertex: -(L x) . n / (2 A) with the rest cotan Laplacian (sim.bending), positive for
  a sphere seen from outside with the normal on the sheet's +z side; crease and boundary
  vertices take the mean of their inside neighbours.
* Regime: decided from these shape numbers (sim.regime), never from l / w.

All lengths mm, angles radians inside, degrees in ``to_dict`` outputs.
"""

from __future__ import annotations

import math

import numpy as np

from accordion.measure import measure_crease
from accordion.polyline import densify

from .assembly import hinge_angles
from .bending import cotan_laplacian
from .mesh import TRANSVERSE

__all__ = ["full_sheet", "central_crease", "measure_R", "psi_edge", "twist_profile", "mean_curvature"]


def full_sheet(result) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The whole sheet: a half model mirrored across its mirror plane.

    Returns
    -------
    x : (n', 3) float ndarray, mm
        Equilibrium positions.
    X : (n', 3) float ndarray, mm
        Rest (flat) positions.
    faces : (m', 3) int ndarray, counter-clockwise in the rest sheet.
    source : (n',) int ndarray
        Index of the solved node each full-sheet node comes from (``mesh.inside[source]``
        marks the full sheet's inside vertices).
    """
    mesh, x = result.mesh, result.x
    X = mesh.vertices
    n = len(X)
    if mesh.mirror_y is None:
        return x.copy(), X.copy(), mesh.faces.copy(), np.arange(n)
    ym = mesh.mirror_y
    on = np.abs(X[:, 1] - ym) < 1e-9
    off = np.flatnonzero(~on)
    new_index = np.arange(n)
    new_index[off] = n + np.arange(len(off))
    xm = x[off].copy()
    xm[:, 1] = 2 * ym - xm[:, 1]
    Xm = X[off].copy()
    Xm[:, 1] = 2 * ym - Xm[:, 1]
    fm = new_index[mesh.faces][:, ::-1]
    return (np.vstack([x, xm]), np.vstack([X, Xm]), np.vstack([mesh.faces, fm]),
            np.concatenate([np.arange(n), off]))


def central_crease(x: np.ndarray, X: np.ndarray, used: np.ndarray | None = None) -> np.ndarray:
    """Equilibrium central-crease nodes (rest x = 0), ordered by rest y; (k, 3) mm.

    ``used`` (bool per node) leaves out grid nodes inside holes."""
    return x[_crease_nodes(X, used)]


def _crease_nodes(X: np.ndarray, used: np.ndarray | None = None) -> np.ndarray:
    """Indices of the central-crease nodes (rest x = 0), ordered by rest y."""
    on = np.abs(X[:, 0]) < 1e-9
    idx = np.flatnonzero(on if used is None else on & used)
    return idx[np.argsort(X[idx, 1])]


def measure_R(result):
    """CreaseMeasurement of the central crease (accordion.measure) and the points used."""
    x, X, _, source = full_sheet(result)
    nodes = _crease_nodes(X, result.mesh.in_faces[source])
    pts = x[nodes]
    l = result.pattern.l
    edges = (np.abs(np.abs(X[:, 0]) - l) < 1e-9)
    towards = x[edges].mean(axis=0) - pts.mean(axis=0)
    # The crease is straight between mesh nodes: measure it densely sampled (the paper's
    # R), not on the nodes alone (on a coarse mesh those are the vertices: R_vertex).
    per = max(1, int(np.ceil(20 * (result.pattern.N + 1) / max(len(pts) - 1, 1))))  # ~20 per face width
    # The vertices are where the transverse creases cross (rest y = k w), not searched: on
    # a sheet whose faces bend next to the crease the best N + 1 lines need not break there
    # (N=5 l=45 w=10 t=0.3 with holes, a symmetric state: found turning 7.9, 5.1, 5.5, 5.9,
    # 11.2 deg at vertices 21.7 ... -19.3 mm from the middle instead of +-19, +-9.5, 0).
    p = result.pattern
    Y = densify(X[nodes, 1:2], per)[:, 0]
    # piece k: rest k w <= y <= (k+1) w (a node at a vertex, on a mesh without holes, in both);
    # the tolerance keeps a mirrored node a rounding off its vertex in both too (a symmetric state
    # measures symmetrically)
    tol = 1e-9 * p.w
    k = np.arange(p.N + 1)
    pieces = np.column_stack([np.searchsorted(Y, k * p.w - tol, "left"),
                              np.searchsorted(Y, (k + 1) * p.w + tol, "right")])
    pieces[0, 0], pieces[-1, 1] = 0, len(Y)
    ok = np.all(pieces[:, 1] - pieces[:, 0] >= 3)
    m = measure_crease(densify(pts, per), N=p.N, w=p.w, towards=towards, breaks=pieces if ok else None)
    return m, pts


def psi_edge(result) -> dict:
    """Opening angle of each transverse crease at the free edges.

    Returns
    -------
    dict with ``psi_edge_deg`` ({crease index: [left, right]}, degrees, the whole sheet),
    ``psi_edge_dev2_deg2`` (mean of (Psi_edge - Psi0)^2 over all halves, deg^2).
    """
    model, mesh, pattern = result.model, result.mesh, result.pattern
    if getattr(model, "band", None) is not None:
        return _dev2(_band_psi_edge(result), pattern, mesh.mirror_y is not None)
    phi, phig = hinge_angles(model, result.x)
    X = mesh.vertices
    l = pattern.l
    out: dict[int, list] = {}

    def collect(edges, angles, crease, kind):
        for sel in np.flatnonzero(kind == TRANSVERSE):
            a, b = edges[sel, 0], edges[sel, 1]
            xe = max(abs(X[a, 0]), abs(X[b, 0]))
            if abs(xe - l) < 1e-9:
                side = 0 if X[a, 0] + X[b, 0] < 0 else 1
                out.setdefault(int(crease[sel]), [math.nan, math.nan])[side] = math.degrees(
                    math.pi - abs(angles[sel]))

    h = mesh.hinges[model.creases]
    collect(h, phi, mesh.hinge_crease[model.creases], mesh.hinge_kind[model.creases])
    collect(mesh.ghosts, phig, mesh.ghost_crease, mesh.ghost_kind)
    return _dev2(out, pattern, mesh.mirror_y is not None)


def _dev2(out: dict, pattern, half: bool) -> dict:
    if half:  # crease i mirrors crease N + 1 - i, sides unchanged
        for i in list(out):
            out.setdefault(pattern.N + 1 - i, list(out[i]))
    psi0 = pattern.psi0_deg
    vals = np.array([v for i in sorted(out) for v in out[i]], float)
    dev2 = float(np.nanmean((vals - psi0) ** 2)) if vals.size else None
    return {"psi_edge_deg": {str(i): out[i] for i in sorted(out)}, "psi_edge_dev2_deg2": dev2}


def _band_psi_edge(result, at: float = 1.0) -> dict[int, list]:
    """Psi_edge of the crease-band model: the opening angle between the free edge's last
    column's triangles nearest to y = i w -+ ``at`` S0 outside the band (the fold is spread
    over the band, so no single mesh edge carries it; ``at`` = 1: the triangles touching the
    band, the band model's counterpart of the line hinge's last edge), degrees.

    The faces bend sharply next to the free edge, so the number depends on where it is read:
    N=3 l=12 w=10 t=0.3, h_min = r/3, r/6, r/12 (2026-12-14): mean (Psi_edge - Psi0)^2 = 24.1,
    22.5, 11.7 deg^2 at the band (``at`` = 1), 102, 102, 134 at 2 S0, 463, 663, 699 at 4 S0."""
    mesh, p, x = result.mesh, result.pattern, result.x
    X = mesh.vertices
    f = mesh.faces
    S0 = p.S0
    cy = X[f, 1].mean(axis=1)
    lo_y, hi_y = X[f, 1].min(axis=1), X[f, 1].max(axis=1)
    n = np.cross(x[f[:, 1]] - x[f[:, 0]], x[f[:, 2]] - x[f[:, 0]])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    out: dict[int, list] = {}
    m = mesh.mirror_y
    for side, edge in ((0, -p.l), (1, p.l)):
        col = np.isclose(X[f, 0], edge, atol=1e-9 * p.l).any(axis=1)
        for i in range(1, p.N + 1):
            below = np.flatnonzero(col & (hi_y <= i * p.w - S0 + 1e-9))
            above = np.flatnonzero(col & (lo_y >= i * p.w + S0 - 1e-9))
            if not len(below):
                continue
            nb = n[below[np.argmin(np.abs(cy[below] - (i * p.w - at * S0)))]]
            if m is not None and abs(i * p.w - m) < 1e-9 * p.w:
                na = nb * [1.0, -1.0, 1.0]  # the mirror crease: the image of the triangle below
            elif len(above):
                na = n[above[np.argmin(np.abs(cy[above] - (i * p.w + at * S0)))]]
            else:
                continue
            c = nb @ na / (np.linalg.norm(nb) * np.linalg.norm(na))
            out.setdefault(i, [math.nan, math.nan])[side] = math.degrees(math.pi - math.acos(np.clip(c, -1, 1)))
    return out


def twist_profile(result) -> dict:
    """eta(s) = w dphi/ds along the face next to the middle transverse crease (Eq. 4).

    Returns
    -------
    dict with ``s_mm`` (mid points, distance to the vertex along the crease) and
    ``eta_left``, ``eta_right`` (dimensionless; w dphi/ds with dphi in radians), and the
    profiles they come from: ``r_left_mm``, ``r_right_mm`` (the mesh columns' distances to
    the central crease) with ``phi_left_rad``, ``phi_right_rad`` (rotation of the across-face
    direction, :func:`accordion.regime.rotation_profile`); None values when the face has
    fewer than two cells across.  The face is the one between creases m - 1 and m,
    m = (N+1)//2; on a full model the mirror face (between N+1-m and N+2-m, its image under
    the pattern's mirror symmetry) is measured too, as ``r_left_mirror_mm``,
    ``phi_left_mirror_rad``, ... (None on a half model, where it is the same face): a state
    that breaks the symmetry is reached as either of two mirror images, and the regime
    (:func:`sim.regime.classify_regime`) pools both faces so that it does not depend on
    which (the scan measures both too, ``scan.regime``).
    """
    mesh, p = result.mesh, result.pattern
    m = (p.N + 1) // 2
    out, s_mm = _face_twist(result, m - 1, m, "")
    mirror = (p.N + 1 - m, p.N + 2 - m)
    if mesh.mirror_y is None and mirror != (m - 1, m):
        out.update(_face_twist(result, *mirror, "_mirror")[0])
    else:
        out.update(_no_twist("_mirror"))
    return {"s_mm": s_mm, **out}


def _no_twist(suffix: str) -> dict:
    """The profile keys of one face (names ending with ``suffix``), all None."""
    return {key: None for side in ("left", "right")
            for key in (f"eta_{side}{suffix}", f"r_{side}{suffix}_mm", f"phi_{side}{suffix}_rad")}


def _face_twist(result, crease_lo: int, crease_hi: int, suffix: str) -> tuple[dict, list | None]:
    """Twist profiles of the face between transverse creases crease_lo and crease_hi
    (indices of y = i w), both sides of the central crease, keys ending with ``suffix``;
    and the mid points of the right side's columns, mm (None when it has too few)."""
    from accordion.regime import rotation_profile

    mesh, x, p = result.mesh, result.x, result.pattern
    j_hi = int(np.argmin(np.abs(mesh.ys - crease_hi * p.w)))
    j_lo = int(np.argmin(np.abs(mesh.ys - crease_lo * p.w)))
    out, s_mm = _no_twist(suffix), None
    i0 = int(np.argmin(np.abs(mesh.xs)))
    used = mesh.in_faces
    k0 = 0
    while i0 + k0 + 1 < len(mesh.xs) and not (used[mesh.corner(i0 + k0, j_hi)]
                                              and used[mesh.corner(i0 + k0, j_lo)]):
        k0 += 1  # start outside the holes at the vertices
    for side, cols in (("right", range(i0 + k0, len(mesh.xs))), ("left", range(i0 - k0, -1, -1))):
        cols = list(cols)
        if len(cols) < 2:
            continue
        d = np.array([x[mesh.corner(i, j_hi)] - x[mesh.corner(i, j_lo)] for i in cols])
        phi = rotation_profile(d)
        s = np.abs(mesh.xs[cols])
        out[f"eta_{side}{suffix}"] = (p.w * np.diff(phi) / np.diff(s)).tolist()
        out[f"phi_{side}{suffix}_rad"] = phi.tolist()
        out[f"r_{side}{suffix}_mm"] = s.tolist()
        if side == "right":
            s_mm = (0.5 * (s[1:] + s[:-1])).tolist()
    return out, s_mm


def mean_curvature(x: np.ndarray, X: np.ndarray, faces: np.ndarray,
                   inside: np.ndarray | None = None) -> np.ndarray:
    """Per-vertex mean curvature H = (k1 + k2)/2, 1/mm (see module docstring for the sign).

    Parameters
    ----------
    x : (n, 3) float ndarray, mm
        Deformed positions.
    X : (n, 3) float ndarray, mm
        Flat rest positions.
    faces : (m, 3) int ndarray
    inside : (n,) bool ndarray, optional
        Vertices inside faces (``Mesh.inside``); default: the interior vertices of the mesh.
        The others (creases, boundary) take the mean H of their inside neighbours.

    Returns
    -------
    (n,) float ndarray, 1/mm (NaN where no inside neighbour exists).
    """
    L, area = cotan_laplacian(X, faces)
    n = len(X)
    tri = x[faces]
    fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    vn = np.zeros((n, 3))
    for k in range(3):
        np.add.at(vn, faces[:, k], fn)
    vn /= np.maximum(np.linalg.norm(vn, axis=1, keepdims=True), 1e-300)
    H = -np.sum((L @ x) * vn, axis=1) / (2.0 * np.maximum(area, 1e-300))
    if inside is None:
        inside = np.abs(L @ X).max(axis=1) < 1e-9 * max(np.abs(X).max(), 1.0)
    import scipy.sparse as sp

    bad = ~np.asarray(inside, bool)
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    A = sp.csr_matrix((np.ones(2 * len(e)), (np.concatenate([e[:, 0], e[:, 1]]),
                                             np.concatenate([e[:, 1], e[:, 0]]))), shape=(n, n))
    A.data[:] = 1.0
    H = np.where(bad, np.nan, H)
    for _ in range(3):  # crease and boundary vertices take the mean of their valid neighbours
        known = np.isfinite(H)
        if known.all():
            break
        num = A @ np.where(known, H, 0.0)
        den = A @ known.astype(float)
        with np.errstate(invalid="ignore", divide="ignore"):
            H = np.where(known, H, np.where(den > 0, num / den, np.nan))
    return H
