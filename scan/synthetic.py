"""Generated accordion scans with known ground truth: idealised geometry
(:func:`accordion_scan`) and states of our own simulator (:func:`scan_of_state`).

The surface: a sharp mountain ridge (the central crease) along a circular arc of radius
R; two flanks leaving it at ``flank_deg`` below the ridge's tangent plane; pleats that
fold the flanks about the transverse creases s = i w (a triangle wave whose amplitude
grows with the distance to the ridge and switches sign across it, as the pattern's
mountain/valley assignment does).  Then the defects of a structured-light scan: noise,
holes (one of them on the crease), outlier spikes and a random rigid pose.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from accordion.synthetic import rotation_matrix

from .surfaces import grid_faces

__all__ = ["AccordionScan", "accordion_scan", "scan_of_state", "ideal_twist_contrast", "buckle_free_edges"]


@dataclass(frozen=True)
class AccordionScan:
    """A generated scan and its truth.

    Attributes
    ----------
    vertices : (n, 3) float ndarray, mm
    faces : (m, 3) int ndarray
    crease : (k, 3) float ndarray, mm
        The true central crease, densely sampled, in the scan's (posed) frame.
    R : float
        True radius of the crease, mm.
    is_outlier : (n,) bool ndarray
    towards : (3,) float ndarray
        Direction from the crease to the free edges (down the flanks), posed frame.
    N, w, l : int, float, float
        Pattern.
    """

    vertices: np.ndarray
    faces: np.ndarray
    crease: np.ndarray
    R: float
    is_outlier: np.ndarray
    towards: np.ndarray
    N: int
    w: float
    l: float


def _tri(x):
    """Triangle wave of period 2, values in [-1, 1], kinks at the integers."""
    return 1.0 - 2.0 * np.abs(((x + 1.0) % 2.0) - 1.0)


def _polygon_frame(S, R, N, w):
    """Crease points and flank 'inward' directions for arc-length parameters S along the
    polygon of N+1 chords of length w inscribed in the circle of radius R (centre (0, 0, -R),
    plane x = 0, symmetric about y = 0)."""
    half = math.asin(w / (2 * R))  # half the angle subtended by one chord
    ang = (np.arange(N + 2) - (N + 1) / 2) * 2 * half
    Vtx = np.column_stack([np.zeros(N + 2), R * np.sin(ang), R * np.cos(ang) - R])
    inward_v = np.column_stack([np.zeros(N + 2), -np.sin(ang), -np.cos(ang)])  # bisector normals
    # ends: the normal of the end segment
    for k, seg in ((0, 0), (N + 1, N)):
        mid = 0.5 * (ang[seg] + ang[seg + 1])
        inward_v[k] = [0.0, -math.sin(mid), -math.cos(mid)]
    L = (N + 1) * w
    t = np.clip((np.asarray(S) + L / 2) / w, 0, N + 1 - 1e-12)
    i = np.floor(t).astype(int)
    lam = (t - i)[:, None]
    C = (1 - lam) * Vtx[i] + lam * Vtx[i + 1]
    Nc = (1 - lam) * inward_v[i] + lam * inward_v[i + 1]
    sd = np.linspace(-L / 2, L / 2, 4001)
    td = np.clip((sd + L / 2) / w, 0, N + 1 - 1e-12)
    idd = np.floor(td).astype(int)
    ld = (td - idd)[:, None]
    crease = (1 - ld) * Vtx[idd] + ld * Vtx[idd + 1]
    return C, Nc, crease, sd


def _flanks(C, Nc, S, U, L, w, flank_deg, pleat):
    """Points of the idealised sheet at (S along the ridge, U across it) from the ridge
    points C and their inward normals Nc: flanks at ``flank_deg`` below the ridge's
    tangent plane, pleated by a triangle wave in S whose amplitude grows as pleat * U."""
    a = math.radians(flank_deg)
    au = np.abs(U)
    X = C + (np.sign(U) * math.cos(a) * au)[:, None] * np.array([1.0, 0.0, 0.0]) + (math.sin(a) * au)[:, None] * Nc
    return X + (pleat * U * _tri((S + L / 2) / w))[:, None] * Nc


def _arc_frame(S, R):
    """Ridge points and inward normals on the circle of radius R (centre (0, 0, -R))."""
    phi = np.asarray(S, float) / R
    C = np.column_stack([np.zeros_like(phi), R * np.sin(phi), R * np.cos(phi) - R])
    Nc = np.column_stack([np.zeros_like(phi), -np.sin(phi), -np.cos(phi)])  # towards the centre
    return C, Nc


def ideal_twist_contrast(R: float = 60.0, N: int = 9, w: float = 10.0, l: float = 30.0, *,
                         flank_deg: float = 30.0, pleat: float = 0.09) -> float:
    """The exact twist contrast (:func:`accordion.regime.twist_contrast`) of
    :func:`accordion_scan`'s surface (circular ridge): the chord between the transverse
    creases bounding the face S = -w..0 (next to the middle one for odd N) at distance d
    across the ridge, from the surface's formula, against d = 0..l."""
    from accordion.regime import rotation_profile, twist_contrast

    L = (N + 1) * w
    d = np.linspace(0.0, l, 601)
    ends = []
    for s0 in (-w, 0.0):
        S = np.full_like(d, s0)
        C, Nc = _arc_frame(S, R)
        ends.append(_flanks(C, Nc, S, d, L, w, flank_deg, pleat))
    return twist_contrast([(d, rotation_profile(ends[1] - ends[0]))], w)


def buckle_free_edges(A: AccordionScan, amplitude: float = 8.0, waves: float = 1.5) -> AccordionScan:
    """A copy of an unposed :func:`accordion_scan` whose outer halves are waved out of
    plane along the sheet (regime III by construction): x += amplitude f sin(2 pi waves
    y / L), f rising as ((|x| - x0) / (x1 - x0))^2 from 0 at 0.4 of the half-width x1 to 1
    at the free edges.  The crease is left in place."""
    V = np.array(A.vertices, float)
    x, y = V[:, 0], V[:, 1]
    x1 = float(np.abs(x).max())
    x0 = 0.4 * x1
    f = np.clip((np.abs(x) - x0) / (x1 - x0), 0, 1) ** 2
    V[:, 0] += amplitude * f * np.sin(2 * np.pi * waves * y / ((A.N + 1) * A.w))
    return AccordionScan(V, A.faces, A.crease, A.R, A.is_outlier, A.towards, A.N, A.w, A.l)


def accordion_scan(
    R: float = 60.0,
    N: int = 9,
    w: float = 10.0,
    l: float = 30.0,
    *,
    spacing: float = 0.4,
    noise: float = 0.1,
    flank_deg: float = 30.0,
    pleat: float = 0.09,
    n_holes: int = 3,
    hole_radius: tuple[float, float] = (1.0, 2.5),
    outlier_fraction: float = 0.005,
    outlier_range: tuple[float, float] = (1.0, 5.0),
    pose: bool = True,
    polygonal: bool = False,
    rng: np.random.Generator | None = None,
) -> AccordionScan:
    """Triangle mesh of an idealised folded accordion, as a scanner would return it.

    Parameters
    ----------
    R : float
        Radius of the central crease, mm.
    N, w, l : int, float, float
        Pattern: crease length (N+1) w, half-width l of the sheet, mm.
    spacing : float
        Grid spacing (about the mean edge length), mm.
    noise : float
        Standard deviation of the isotropic vertex noise per axis, mm.
    flank_deg : float
        Angle of the flanks below the ridge's tangent plane, degrees.
    pleat : float
        Pleat amplitude per mm of distance from the ridge (transverse folds).
    n_holes : int
        Holes cut into the surface; the first lies on the crease.
    hole_radius : (2,) float
        Range of hole radii, mm.
    outlier_fraction : float
        Fraction of vertices displaced by a random vector of length in ``outlier_range``.
    pose : bool
        Apply a random rotation and a translation up to 100 mm.
    polygonal : bool
        The crease is the polygon of N+1 straight segments of length w whose vertices
        lie on the circle of radius R (the paper's picture: turning angle
        2 asin(w / 2R) at each vertex); the flanks are ruled between the transverse
        directions at the vertices (slightly twisted faces).  ``R`` then is the circle
        through the vertices; the dense best-fit radius differs by O(dtheta^2).
    rng : numpy.random.Generator

    Returns
    -------
    AccordionScan
    """
    rng = np.random.default_rng(0) if rng is None else rng
    L = (N + 1) * w
    ns = int(round(L / spacing)) + 1
    nu = 2 * int(round(l / spacing)) + 1
    s = np.linspace(-L / 2, L / 2, ns)
    u = np.linspace(-l, l, nu)
    S, U = np.meshgrid(s, u, indexing="ij")
    S, U = S.ravel(), U.ravel()
    if polygonal:
        C, Nc, crease, s_dense = _polygon_frame(S, R, N, w)
    else:
        C, Nc = _arc_frame(S, R)
    X = _flanks(C, Nc, S, U, L, w, flank_deg, pleat)
    F = grid_faces(ns, nu)
    if noise > 0:
        X = X + noise * rng.standard_normal(X.shape)

    # holes: delete vertices inside discs of the (s, u) parameter plane
    keep = np.ones(len(X), bool)
    for i in range(n_holes):
        r = rng.uniform(*hole_radius)
        sc = rng.uniform(-0.35 * L, 0.35 * L)
        uc = 0.0 if i == 0 else rng.uniform(-0.8 * l, 0.8 * l)
        keep &= (S - sc) ** 2 + (U - uc) ** 2 > r * r
    X, F = _drop_vertices(X, F, keep)
    X, is_out = _defects(X, F, rng, 0.0, outlier_fraction, outlier_range)  # noise came before the holes

    if not polygonal:
        t = np.linspace(-L / 2, L / 2, 2001) / R
        crease = np.column_stack([np.zeros_like(t), R * np.sin(t), R * np.cos(t) - R])
    towards = np.array([0.0, 0.0, -1.0])
    if pose:
        X, crease, towards = _random_pose(rng, X, crease, towards)
    return AccordionScan(X, F.astype(np.int64), crease, float(R), is_out, towards, N, float(w), float(l))


def _drop_vertices(X, F, keep):
    """Remove the vertices where ``keep`` is False and every face touching them."""
    new = np.full(len(X), -1)
    new[keep] = np.arange(int(keep.sum()))
    return X[keep], new[F[np.all(keep[F], axis=1)]]


def _random_pose(rng, X, crease, towards):
    """A random rotation and a translation up to 100 mm applied to a scan and its truth."""
    Q = rotation_matrix(rng.standard_normal(3), rng.uniform(0, 2 * math.pi))
    T = rng.uniform(-100, 100, 3)
    return X @ Q.T + T, crease @ Q.T + T, Q @ towards


def _defects(X, F, rng, noise, outlier_fraction, outlier_range):
    """Vertex noise and outlier spikes of a structured-light scan (on a copy)."""
    X = np.array(X, float)
    if noise > 0:
        X = X + noise * rng.standard_normal(X.shape)
    is_out = np.zeros(len(X), bool)
    k = int(round(outlier_fraction * len(X)))
    if k:
        idx = rng.choice(len(X), k, replace=False)
        d = rng.standard_normal((k, 3))
        d /= np.linalg.norm(d, axis=1)[:, None]
        X[idx] += d * rng.uniform(*outlier_range, size=(k, 1))
        is_out[idx] = True
    return X, is_out


def scan_of_state(
    vertices: np.ndarray,
    faces: np.ndarray,
    rest_vertices: np.ndarray,
    crease: np.ndarray,
    N: int,
    w: float,
    l: float,
    *,
    spacing: float = 0.45,
    noise: float = 0.05,
    n_holes: int = 3,
    hole_radius: tuple[float, float] = (1.0, 2.5),
    outlier_fraction: float = 0.005,
    outlier_range: tuple[float, float] = (1.0, 5.0),
    pose: bool = True,
    rng: np.random.Generator | None = None,
) -> AccordionScan:
    """A structured-light scan of a simulated folded state.

    The scanner's samples are a regular grid of the *flat* sheet (spacing ``spacing``,
    grid lines on the central crease x = 0 and on every transverse crease y = i w, so the
    folds stay sharp), mapped onto the folded state by the simulation's own piecewise
    linear interpolation (barycentric coordinates of the rest triangle containing each
    sample, ``matplotlib.tri.LinearTriInterpolator``).  The result is one conforming
    surface with uniform density, as a scanner gives, not a subdivision of the
    simulation's graded elements (whose T-junctions would read as boundaries).  Then the
    scan's defects: isotropic noise, holes (balls around surface points, the first on
    the crease), outlier spikes and a random rigid pose.

    Parameters
    ----------
    vertices : (n, 3) float ndarray, mm
        The folded state (whole sheet, e.g. :func:`sim.observables.full_sheet`).
    faces : (m, 3) int ndarray
    rest_vertices : (n, 3) float ndarray, mm
        The same vertices in the flat sheet (z = 0), x across the central crease,
        y along it.
    crease : (k, 3) float ndarray, mm
        The simulation's central crease (``crease_points``): the truth.
    N, w, l : int, float, float
        The pattern.
    spacing : float
        Grid spacing in the flat sheet, mm (about the scan's mean edge).
    noise : float
        Standard deviation of the vertex noise per axis, mm.
    n_holes, hole_radius, outlier_fraction, outlier_range, pose, rng
        As for :func:`accordion_scan`.

    Returns
    -------
    AccordionScan
        ``R`` is the radius the shared measurement gives on the simulated crease (what
        the simulation reports as R_sim); ``crease`` is that crease, densified.
    """
    import matplotlib.tri as mtri

    from accordion.measure import measure_crease
    from accordion.polyline import densify

    rng = np.random.default_rng(0) if rng is None else rng
    x = np.asarray(vertices, float)
    X = np.asarray(rest_vertices, float)
    tri = mtri.Triangulation(X[:, 0], X[:, 1], np.asarray(faces, np.int64))
    x0, x1 = float(X[:, 0].min()), float(X[:, 0].max())
    y0, y1 = float(X[:, 1].min()), float(X[:, 1].max())
    nx = 2 * max(1, math.ceil(0.5 * (x1 - x0) / spacing))  # even: x = 0 is a grid line
    ny = max(1, math.ceil(w / spacing)) * max(1, round((y1 - y0) / w))  # y = i w are grid lines
    gx = np.linspace(x0, x1, nx + 1)
    gy = np.linspace(y0, y1, ny + 1)
    GX, GY = np.meshgrid(gx, gy, indexing="ij")
    finder = tri.get_trifinder()
    inside = finder(GX.ravel(), GY.ravel()) >= 0
    V = np.column_stack([mtri.LinearTriInterpolator(tri, x[:, k])(GX.ravel(), GY.ravel()).filled(np.nan)
                         for k in range(3)])
    inside &= np.all(np.isfinite(V), axis=1)
    F = grid_faces(nx + 1, ny + 1)
    F = F[np.all(inside[F], axis=1)]

    crease = densify(np.asarray(crease, float), 20)
    m = measure_crease(crease, N=N, w=w)
    keep = inside.copy()
    for i in range(n_holes):
        r = rng.uniform(*hole_radius)
        c = crease[rng.integers(len(crease) // 6, 5 * len(crease) // 6)] if i == 0 else V[rng.choice(
            np.flatnonzero(inside))]
        keep &= np.sum((V - c) ** 2, axis=1) > r * r
    F = F[np.all(keep[F], axis=1)]
    used = np.zeros(len(V), bool)
    used[F.ravel()] = True
    V, F = _drop_vertices(V, F, used)
    towards = _unit3(V.mean(axis=0) - crease.mean(axis=0))  # from the ridge down the flanks
    X_out, is_out = _defects(V, F, rng, noise, outlier_fraction, outlier_range)
    if pose:
        X_out, crease, towards = _random_pose(rng, X_out, crease, towards)
    return AccordionScan(X_out, F.astype(np.int64), crease, float(m.R), is_out, towards, int(N), float(w),
                         float(l))


def _unit3(v):
    n = float(np.linalg.norm(v))
    return v / n if n > 0 else np.array([0.0, 0.0, -1.0])
