"""Triangle meshes of the curved accordion whose edges follow every crease line.

The sheet is cut by the crease lines (x = 0 and y = i w) into rectangular faces; each face
is covered by a tensor grid of cells.  ``resolution='coarse'``: one cell per face split into
four triangles by a centre node, the N5B8 panel of MERLIN2 (Liu & Paulino 2017,
doi:10.1098/rspa.2017.0348).  ``medium``, ``fine`` or an ``h_mm``: a grid graded from small
cells next to the creases and vertices to larger ones inside the faces, each cell split
into two right triangles along alternating diagonals.  Right triangles make the cotangent
Laplacian of the bending energy the 5-point stencil, exact on quadratics in every
direction, so a cylinder stores the same energy at any angle to the mesh (measured in
``tests/sim/test_calibration.py``; crossed cells of aspect ratio != 1 have obtuse triangles
and failed that test).

Units: mm.  Frame: the pattern's flat frame (x across, y along the central crease, z = 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from accordion.pattern import Pattern

__all__ = ["Mesh", "graded_nodes", "grid_mesh", "accordion_mesh", "check_holes", "resolution_sizes",
           "RESOLUTIONS"]

# Hinge kinds
BENDING, CENTRAL, TRANSVERSE = 0, 1, 2
RESOLUTIONS = ("coarse", "medium", "fine")
#: most grid nodes a mesh may have (3 DOFs each): beyond it the sparse factorisation alone
#: needs tens of GB; an element size that asks for more is refused before any allocation
#: (an outside check gave --h-mm 1e-9 and got 'out of memory', exit 3)
MAX_NODES = 2_000_000


class MeshTooLarge(ValueError):
    """The requested element size gives more than MAX_NODES nodes."""


@dataclass(frozen=True)
class Mesh:
    """A flat triangle mesh with its hinges.

    Attributes
    ----------
    vertices : (n, 3) float ndarray, mm
        Rest (flat, z = 0) positions.
    faces : (m, 3) int ndarray
        Counter-clockwise seen from +z.
    hinges : (h, 4) int ndarray
        ``[v0, v1, v2, v3]``: interior edge v0-v1, triangles (v0, v1, v2) and (v1, v0, v3).
    hinge_kind : (h,) int ndarray
        0 face bending, 1 central crease, 2 transverse crease.
    hinge_sign : (h,) int ndarray
        +1 mountain, -1 valley, 0 for face hinges.
    hinge_crease : (h,) int ndarray
        Transverse crease index 1..N, 0 for the central crease, -1 for face hinges.
    ghosts : (g, 3) int ndarray
        Half model: boundary edges ``[v0, v1, v2]`` on the mirror plane ``y = mirror_y``;
        their hinge is completed by the mirror image of v2.  Empty for a full model.
    ghost_kind, ghost_sign, ghost_crease : (g,) int ndarray
        As for hinges.
    mirror_y : float or None
        The mirror plane of a half model, mm.
    xs, ys : 1-D float ndarray
        Grid lines of the corner nodes; corner node (i, j) has index ``j * len(xs) + i``.
    inside : (n,) bool ndarray
        Vertices inside a face: neither on a crease line nor on the boundary.
    cells : str
        'crossed' or 'diagonal' (see :func:`grid_mesh`).
    used : (n,) bool ndarray or None
        Nodes that belong to a triangle; None when all do.  Grid nodes inside the holes at
        the vertices keep their index (so that ``corner`` stays valid) but no triangle.
    pattern : Pattern or None
        The pattern whose creases the hinges follow (None for a plain plate).
    """

    vertices: np.ndarray
    faces: np.ndarray
    hinges: np.ndarray
    hinge_kind: np.ndarray
    hinge_sign: np.ndarray
    hinge_crease: np.ndarray
    ghosts: np.ndarray
    ghost_kind: np.ndarray
    ghost_sign: np.ndarray
    ghost_crease: np.ndarray
    mirror_y: float | None
    xs: np.ndarray
    ys: np.ndarray
    inside: np.ndarray
    cells: str = "crossed"
    used: np.ndarray | None = None
    pattern: Pattern | None = None

    @property
    def h_min(self) -> float:
        """Smallest grid spacing, mm: on shell meshes the elements at the creases (5-10% above
        the nominal h_min: graded_nodes spaces by the size field's mean over each interval),
        on the coarse mesh the shorter side of a face."""
        return float(min(np.min(np.diff(self.xs)), np.min(np.diff(self.ys))))

    @property
    def in_faces(self) -> np.ndarray:
        """(n,) bool: the node belongs to a triangle (False inside the holes at vertices)."""
        return np.ones(len(self.vertices), bool) if self.used is None else self.used

    @property
    def n_vertices(self) -> int:
        return len(self.vertices)

    def corner(self, i: int, j: int) -> int:
        """Index of the corner node on grid line x = xs[i], y = ys[j]."""
        return int(j * len(self.xs) + i)

    def column(self, x: float) -> np.ndarray:
        """Corner nodes on the grid line x (closest), ordered by increasing y."""
        i = int(np.argmin(np.abs(self.xs - x)))
        return np.arange(len(self.ys)) * len(self.xs) + i

    def row(self, y: float) -> np.ndarray:
        """Corner nodes on the grid line y (closest), ordered by increasing x."""
        j = int(np.argmin(np.abs(self.ys - y)))
        return j * len(self.xs) + np.arange(len(self.xs))


def graded_nodes(a: float, b: float, h_min: float, h_max: float, growth: float = 0.3,
                 refine: tuple[bool, bool] = (True, True)) -> np.ndarray:
    """Nodes on [a, b] whose spacing grows from ``h_min`` at the refined ends to ``h_max``.

    The target spacing is h(s) = min(h_max, h_min + growth * d(s)), d the distance to the
    nearest refined end; nodes are placed at equal increments of the integral of 1/h.

    Returns
    -------
    (k,) float ndarray, mm, increasing, with a and b included.
    """
    if not (b > a and h_max >= h_min > 0):
        raise ValueError(f"need b > a and h_max >= h_min > 0, got {a, b, h_min, h_max}")
    s = np.linspace(a, b, 2001)
    d = np.full_like(s, np.inf)
    if refine[0]:
        d = np.minimum(d, s - a)
    if refine[1]:
        d = np.minimum(d, b - s)
    h = np.minimum(h_max, h_min + growth * d)
    phi = np.concatenate([[0.0], np.cumsum(0.5 * (1 / h[1:] + 1 / h[:-1]) * np.diff(s))])
    n = max(1, math.ceil(phi[-1] - 1e-9))
    if n > MAX_NODES:
        raise MeshTooLarge(f"an element size of {h_min:.3g} mm gives {n:.3g} elements along {b - a:.3g} mm")
    nodes = np.interp(np.linspace(0, phi[-1], n + 1), phi, s)
    nodes[0], nodes[-1] = a, b
    return nodes


def resolution_sizes(pattern: Pattern, resolution: str = "medium", h_mm: float | None = None):
    """Element sizes (h_min, h_max) in mm for a named resolution or an explicit ``h_mm``.

    ``medium``: w/8 at the creases growing to w/3; ``fine``: w/16 to w/6; ``h_mm``: h/3 to h.
    ``coarse`` returns None (one crossed cell per face).
    """
    w = pattern.w
    if h_mm is not None:
        return (h_mm / 3.0, h_mm)
    if resolution == "coarse":
        return None
    if resolution == "medium":
        return (w / 8.0, w / 3.0)
    if resolution == "fine":
        return (w / 16.0, w / 6.0)
    raise ValueError(f"resolution must be one of {RESOLUTIONS} or an h_mm, got {resolution!r}")


def grid_mesh(xs: np.ndarray, ys: np.ndarray, cells: str = "crossed") -> tuple[np.ndarray, np.ndarray]:
    """Triangulation of the tensor grid xs x ys.

    Parameters
    ----------
    xs, ys : 1-D float arrays, mm
    cells : {'crossed', 'diagonal'}
        'crossed': four triangles per cell around a centre node (N5B8 panel);
        'diagonal': two right triangles per cell, the diagonal alternating like a
        union jack, so that no triangle is obtuse and the cotangent Laplacian is the
        5-point stencil (see sim.bending).

    Returns
    -------
    vertices : (n, 3) float ndarray
        Corner nodes first (index ``j * len(xs) + i``), then the cell centres (crossed).
    faces : (k, 3) int ndarray, counter-clockwise from +z.
    """
    xs, ys = np.asarray(xs, float), np.asarray(ys, float)
    nx, ny = len(xs), len(ys)
    X, Y = np.meshgrid(xs, ys)
    corners = np.column_stack([X.ravel(), Y.ravel(), np.zeros(X.size)])
    cx = 0.5 * (xs[1:] + xs[:-1])
    cy = 0.5 * (ys[1:] + ys[:-1])
    CX, CY = np.meshgrid(cx, cy)
    centres = np.column_stack([CX.ravel(), CY.ravel(), np.zeros(CX.size)])
    i, j = np.meshgrid(np.arange(nx - 1), np.arange(ny - 1))
    i, j = i.ravel(), j.ravel()
    a = j * nx + i
    b = a + 1
    c = a + nx + 1
    d = a + nx
    if cells == "diagonal":
        even = (i + j) % 2 == 0
        t1 = np.where(even[:, None], np.column_stack([a, b, c]), np.column_stack([a, b, d]))
        t2 = np.where(even[:, None], np.column_stack([a, c, d]), np.column_stack([b, c, d]))
        return corners, np.concatenate([t1, t2])
    if cells != "crossed":
        raise ValueError(f"cells must be 'crossed' or 'diagonal', got {cells!r}")
    o = nx * ny + j * (nx - 1) + i
    faces = np.concatenate([np.column_stack(t) for t in ((a, b, o), (b, c, o), (c, d, o), (d, a, o))])
    return np.vstack([corners, centres]), faces


def _hinges(faces: np.ndarray, n: int):
    """Interior edges as [v0, v1, v2, v3] and boundary edges as [v0, v1, v2]."""
    e = np.concatenate([faces[:, [0, 1, 2]], faces[:, [1, 2, 0]], faces[:, [2, 0, 1]]])
    key = e[:, 0].astype(np.int64) * n + e[:, 1]
    rkey = e[:, 1].astype(np.int64) * n + e[:, 0]
    order = np.argsort(key)
    pos = np.searchsorted(key[order], rkey)
    pos = np.minimum(pos, len(key) - 1)
    match = key[order][pos] == rkey
    partner = np.where(match, order[pos], -1)
    first = match & (key < rkey)
    hinges = np.column_stack([e[first, 0], e[first, 1], e[first, 2], e[partner[first], 2]])
    boundary = e[~match]
    return hinges, boundary


def _classify(vertices: np.ndarray, edges: np.ndarray, pattern: Pattern | None):
    n_e = len(edges)
    kind = np.zeros(n_e, int)
    sign = np.zeros(n_e, int)
    crease = np.full(n_e, -1)
    if pattern is None:
        return kind, sign, crease
    p0, p1 = vertices[edges[:, 0]], vertices[edges[:, 1]]
    tol = 1e-9 * max(pattern.l, pattern.w)
    central = (np.abs(p0[:, 0]) < tol) & (np.abs(p1[:, 0]) < tol)
    kind[central], sign[central], crease[central] = CENTRAL, 1, 0
    for i in range(1, pattern.N + 1):
        y = i * pattern.w
        on = (np.abs(p0[:, 1] - y) < tol) & (np.abs(p1[:, 1] - y) < tol)
        xm = 0.5 * (p0[:, 0] + p1[:, 0])
        for side, mask in (("left", on & (xm < 0)), ("right", on & (xm > 0))):
            kind[mask], crease[mask] = TRANSVERSE, i
            sign[mask] = 1 if pattern.transverse_assignment(i, side) == "M" else -1
    return kind, sign, crease


def build_mesh(xs, ys, pattern: Pattern | None = None, mirror_y: float | None = None,
               cells: str = "crossed", holes: np.ndarray | None = None, hole_radius: float = 0.0) -> Mesh:
    """Mesh of the grid xs x ys with hinges classified by the pattern's creases.

    Parameters
    ----------
    xs, ys : 1-D float arrays, mm
        Grid lines; for a pattern they must contain x = 0, +-l and y = i w.
    pattern : Pattern, optional
        Without it every hinge is a face hinge (a plain plate).
    mirror_y : float, optional
        The grid's top edge is a mirror plane (half model): its boundary edges become ghosts.
    cells : {'crossed', 'diagonal'}
        See :func:`grid_mesh`.
    holes : (k, 2) float ndarray, mm, optional
        Centres of circular holes: triangles whose centroid is closer than ``hole_radius``
        are removed.
    """
    vertices, faces = grid_mesh(xs, ys, cells)
    used = None
    if holes is not None and len(holes) and hole_radius > 0:
        cen = vertices[faces].mean(axis=1)[:, :2]
        d = np.min(np.linalg.norm(cen[:, None, :] - np.asarray(holes)[None, :, :], axis=2), axis=1)
        faces = faces[d >= hole_radius]
        used = np.bincount(faces.ravel(), minlength=len(vertices)) > 0
    hinges, boundary = _hinges(faces, len(vertices))
    kind, sign, crease = _classify(vertices, hinges, pattern)
    if mirror_y is not None:
        on = (np.abs(vertices[boundary[:, 0], 1] - mirror_y) < 1e-9) & (
            np.abs(vertices[boundary[:, 1], 1] - mirror_y) < 1e-9)
        ghosts = boundary[on]
    else:
        ghosts = np.zeros((0, 3), int)
    gk, gs, gc = _classify(vertices, ghosts, pattern)
    inside = np.ones(len(vertices), bool)
    inside[boundary[:, :2].ravel()] = False
    inside[hinges[kind != BENDING][:, :2].ravel()] = False
    if used is not None:
        inside &= used
    return Mesh(vertices, faces, hinges, kind, sign, crease, ghosts, gk, gs, gc, mirror_y,
                np.asarray(xs, float), np.asarray(ys, float), inside, cells, used, pattern)


def check_holes(pattern: Pattern) -> None:
    """Raise ValueError when the holes of radius r = sqrt(2) S0 at the vertices would take
    more than half of the central crease (4 r > w) or of a transverse crease (2 r > l).

    R is measured on the central crease between the holes: with t = 1.5 mm, w = 10 mm (2 r >
    w) 6 points were left and R = 417 mm came out with exit 0, with t = 0.3 mm, w = 2.6 mm
    (2 r = 0.98 w) 8 points and R = 59 mm (outside-style checks, 2026-12-13).  The paper's holes
    take 2 r / w <= 0.26 (r = 0.42 mm, w >= 3.2 mm)."""
    r = pattern.hole_radius
    if 4.0 * r > pattern.w or 2.0 * r > pattern.l:
        raise ValueError(f"the holes at the vertices (radius sqrt(2) S0 = {r:.3g} mm) would take more than half "
                         f"of the creases of faces {pattern.l:.3g} x {pattern.w:.3g} mm: --holes needs "
                         "4 r <= w and 2 r <= l")


def band_aligned_nodes(a: float, b: float, h_min: float, h_max: float, S0: float, growth: float = 0.3,
                       bands: tuple[bool, bool] = (True, True)) -> np.ndarray:
    """Nodes on [a, b] as :func:`graded_nodes`, but uniform across a crease band at the ends
    ``bands`` names: spacing h = S0 / (m + 1/2) <= h_min from that end to (m + 1) h, so that
    the dual cell of every node lies either in the band [end - S0, end + S0] or outside it
    (the mid point between the m-th and (m+1)-th node is at S0) and the band's rest curvature
    is integrated exactly (:func:`sim.plate.band_rest_curvature`); graded from h beyond."""
    m = max(1, math.ceil(S0 / h_min - 0.5))
    h = S0 / (m + 0.5)
    edge = (m + 1) * h
    lo = a + edge if bands[0] else a
    hi = b - edge if bands[1] else b
    if hi - lo < h:
        raise ValueError(f"the crease bands (half-width S0 = {S0:.3g} mm) leave no face between {a:.3g} and "
                         f"{b:.3g} mm")
    inner = graded_nodes(lo, hi, h, max(h_max, h), growth)
    ends = h * np.arange(m + 1)
    parts = [a + ends] if bands[0] else []
    parts.append(inner)
    if bands[1]:
        parts.append((b - ends)[::-1])
    return np.concatenate(parts)


def accordion_mesh(pattern: Pattern, resolution: str = "medium", h_mm: float | None = None,
                   half: bool = False, growth: float = 0.3, holes: bool = False,
                   sizes: tuple[float, float] | None = None, band: bool = False) -> Mesh:
    """Mesh of the accordion sheet (or its half y <= (N+1)/2 w for odd N with ``half``).

    Parameters
    ----------
    pattern : Pattern
    resolution : {'coarse', 'medium', 'fine'}
        See :func:`resolution_sizes`; ignored when ``h_mm`` is given.
    h_mm : float, optional
        Largest element size, mm (h/3 next to the creases).
    half : bool
        Symmetric half model at the middle transverse crease (requires odd N).
    holes : bool
        Punch a hole of radius sqrt(2) S0 at every vertex (the paper's supplementary, to
        avoid the stress concentration there); needs elements smaller than the hole.
    sizes : (h_min, h_max), mm, optional
        Explicit element sizes at the creases and inside the faces (a refinement study);
        overrides ``resolution`` and ``h_mm`` and, with holes, is used as given.
    band : bool
        The crease-band model's mesh (sim.assembly.build_model(crease_band=True)): uniform
        spacing <= h_min across every crease's band of half-width S0, aligned so that the
        nodes' dual cells end at the band's edges (:func:`band_aligned_nodes`), graded beyond.
    """
    if half and not pattern.symmetric_half:
        raise ValueError("a half model needs an odd N (mirror plane at crease (N+1)/2)")
    if holes:
        check_holes(pattern)
    explicit = sizes is not None
    sizes = tuple(map(float, sizes)) if explicit else resolution_sizes(pattern, resolution, h_mm)
    r_hole = pattern.hole_radius
    if holes and not explicit:
        if sizes is None:
            raise ValueError("holes at the vertices need a shell mesh (medium, fine or h_mm), not coarse")
        # the hole must be resolved: elements at the creases no larger than a third of its radius
        # (measured, N=3 l=12 w=10: R = 57.5, 63.4, 68.1, 67.2 mm for h_min = 0.6, 0.3, 0.15, 0.1)
        sizes = (min(sizes[0], r_hole / 3.0), sizes[1])
    l, w, N = pattern.l, pattern.w, pattern.N
    n_faces_y = (N + 1) // 2 if half else N + 1
    cells = "crossed" if sizes is None else "diagonal"
    if sizes is None:
        xs = np.array([-l, 0.0, l])
        ys = w * np.arange(n_faces_y + 1, dtype=float)
    else:
        h_min, h_max = sizes
        if band:
            xr = band_aligned_nodes(0.0, l, h_min, h_max, pattern.S0, growth, bands=(True, False))
            yf = band_aligned_nodes(0.0, w, h_min, h_max, pattern.S0, growth)
        else:
            xr = graded_nodes(0.0, l, h_min, h_max, growth)
            yf = graded_nodes(0.0, w, h_min, h_max, growth)
        xs = np.concatenate([-xr[::-1], xr[1:]])
        ys = np.concatenate([[0.0]] + [i * w + yf[1:] for i in range(n_faces_y)])
        ys[np.arange(0, len(ys), len(yf) - 1)] = w * np.arange(n_faces_y + 1)
    if len(xs) * len(ys) > MAX_NODES:
        raise MeshTooLarge(f"the mesh would have {len(xs) * len(ys):,} nodes (more than {MAX_NODES:,}): "
                           "use a larger element size")
    mirror = n_faces_y * w if half else None
    centres = pattern.vertices() if holes else None
    return build_mesh(xs, ys, pattern, mirror, cells, centres, r_hole)
