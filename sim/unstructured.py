"""Unstructured triangle meshes of the accordion, graded towards the vertices and creases.

A tensor grid refines whole grid lines: to resolve the holes of radius sqrt(2) S0 at the
vertices (elements a third of the radius, ~0.14 mm at t = 0.1 mm) it refines every crease and
the whole sheet along them, ~24k DOFs for the paper's N=13 l=60 w=14.3 half model.  Here the
sheet is a planar straight-line graph (outline, every crease line, the holes' circles) meshed
by Shewchuk's Triangle (constrained conforming Delaunay with a minimum angle, the
``triangle`` package) and refined until no triangle is larger than the size field

    h(p) = min(h_max, h_crease + g d_line(p), h_vertex + g d_vertex(p)),

d_line the distance to the nearest crease line or free edge, d_vertex the distance to the
nearest vertex (to its hole's rim with holes), g the growth rate.  So the element size falls
to ``h_vertex`` only around the vertices.  Nodes on the crease lines are placed by this
module (Triangle adds none there, switch ``YY``), the same along every transverse crease, so
that the nodes of two creases face each other (:func:`sim.observables.twist_profile` takes
the across-face chords between them).

Face bending on these meshes is :func:`sim.plate.fitted_stencils` (least-squares quadratic
fits, exact on quadratics like the grid's finite differences).
"""

from __future__ import annotations

import math

import numpy as np

from accordion.pattern import Pattern

__all__ = ["tri_mesh"]

#: smallest angle Triangle keeps, degrees
MIN_ANGLE = 28.0
#: area of an equilateral triangle of side h, in units of h^2
_EQ = math.sqrt(3.0) / 4.0


def _line_nodes(a: float, b: float, hfun, n_s: int = 4001) -> np.ndarray:
    """Nodes on [a, b] spaced by ``hfun(s)`` (vectorised), a and b included."""
    s = np.linspace(a, b, n_s)
    h = hfun(s)
    phi = np.concatenate([[0.0], np.cumsum(0.5 * (1 / h[1:] + 1 / h[:-1]) * np.diff(s))])
    n = max(1, math.ceil(phi[-1] - 1e-9))
    nodes = np.interp(np.linspace(0, phi[-1], n + 1), phi, s)
    nodes[0], nodes[-1] = a, b
    return nodes


class _Graph:
    """Points and segments of the planar straight-line graph, points merged by position."""

    def __init__(self, tol: float):
        self.pts: list[tuple[float, float]] = []
        self.index: dict[tuple[int, int], int] = {}
        self.segs: list[tuple[int, int]] = []
        self.tol = tol

    def point(self, x: float, y: float) -> int:
        key = (round(x / self.tol), round(y / self.tol))
        if key not in self.index:
            self.index[key] = len(self.pts)
            self.pts.append((float(x), float(y)))
        return self.index[key]

    def polyline(self, xy: np.ndarray) -> None:
        ids = [self.point(x, y) for x, y in xy]
        self.segs.extend((i, j) for i, j in zip(ids[:-1], ids[1:]) if i != j)


def tri_mesh(pattern: Pattern, h_crease: float, h_max: float, h_vertex: float | None = None,
             half: bool = False, holes: bool = False, growth: float = 0.3):
    """Vertices and triangles of the accordion sheet, graded as in the module docstring.

    Parameters
    ----------
    pattern : Pattern
    h_crease : float, mm
        Element size along the crease lines and free edges.
    h_max : float, mm
        Largest element size inside the faces.
    h_vertex : float, mm, optional
        Element size at the vertices (default ``h_crease``; with holes at most a third of
        the hole radius).
    half : bool
        Only y <= (N+1)/2 w (odd N): the top edge is the mirror plane.
    holes : bool
        Circular holes of radius sqrt(2) S0 at the vertices (a half hole on the mirror plane).
    growth : float
        Growth rate g of the size field.

    Returns
    -------
    vertices : (n, 3) float ndarray, mm (z = 0)
    faces : (m, 3) int ndarray, counter-clockwise seen from +z
    """
    import triangle

    l, w, N = pattern.l, pattern.w, pattern.N
    n_rows = (N + 1) // 2 if half else N + 1
    top = n_rows * w
    r = math.sqrt(2.0) * pattern.S0 if holes else 0.0
    if h_vertex is None:
        h_vertex = h_crease
    if holes:
        h_vertex = min(h_vertex, r / 3.0)
    if not (h_max >= h_crease > 0 and h_crease >= h_vertex > 0):
        raise ValueError(f"need h_max >= h_crease >= h_vertex > 0, got {h_max, h_crease, h_vertex}")
    if holes and 2 * r >= min(l, w):
        raise ValueError(f"holes of radius {r:.3g} mm do not fit faces of {l:.3g} x {w:.3g} mm")
    verts_y = w * np.arange(1, N + 1)
    verts_y = verts_y[verts_y <= top + 1e-12]
    lines_y = np.concatenate([[0.0], verts_y, [top]])

    def size(px, py):
        px, py = np.asarray(px, float), np.asarray(py, float)
        d_line = np.minimum.reduce([np.abs(px), l - np.abs(px),
                                    np.min(np.abs(py[..., None] - lines_y), axis=-1)])
        dv = np.min(np.hypot(px[..., None], py[..., None] - verts_y), axis=-1) - r
        return np.minimum.reduce([np.full(np.shape(px), h_max), h_crease + growth * np.maximum(d_line, 0.0),
                                  h_vertex + growth * np.maximum(dv, 0.0)])

    g = _Graph(1e-9 * max(l, w))
    # transverse creases and the top/bottom edges: the same nodes in x on every crease
    xr = _line_nodes(r, l, lambda s: size(s, np.full_like(s, verts_y[0] if len(verts_y) else 0.0)))
    xe = _line_nodes(0.0, l, lambda s: size(s, np.zeros_like(s)))
    for y in lines_y:
        is_vertex = holes and np.any(np.abs(verts_y - y) < 1e-12)
        xs = xr if is_vertex else xe
        for sgn in (1.0, -1.0):
            g.polyline(np.column_stack([sgn * xs, np.full_like(xs, y)]))
    # the central crease and the free edges x = +-l, face by face
    for j in range(n_rows):
        y0, y1 = j * w, (j + 1) * w
        a = y0 + (r if (holes and j > 0) else 0.0)
        b = y1 - (r if (holes and j + 1 <= N) else 0.0)
        yc = _line_nodes(a, b, lambda s: size(np.zeros_like(s), s))
        g.polyline(np.column_stack([np.zeros_like(yc), yc]))
        ye = _line_nodes(y0, y1, lambda s: size(np.full_like(s, l), s))
        for sgn in (1.0, -1.0):
            g.polyline(np.column_stack([np.full_like(ye, sgn * l), ye]))
    hole_pts = []
    if holes:
        n_q = max(2, math.ceil(0.5 * math.pi * r / h_vertex))  # segments per quarter circle
        for y in verts_y:
            full = y < top - 1e-12
            t = np.linspace(0.0 if full else math.pi, 2 * math.pi, (4 if full else 2) * n_q + 1)
            ring = np.column_stack([r * np.cos(t), y + r * np.sin(t)])
            g.polyline(ring)
            hole_pts.append((0.0, y - 0.5 * r) if not full else (0.0, y))
    pslg = {"vertices": np.array(g.pts), "segments": np.array(g.segs, int)}
    if hole_pts:
        pslg["holes"] = np.array(hole_pts)
    out = triangle.triangulate(pslg, f"pq{MIN_ANGLE:g}YYa{_EQ * h_max**2:.6g}")
    for _ in range(30):
        V, T = out["vertices"], out["triangles"]
        c = V[T].mean(axis=1)
        target = _EQ * size(c[:, 0], c[:, 1]) ** 2
        area = 0.5 * np.abs(np.cross(V[T[:, 1]] - V[T[:, 0]], V[T[:, 2]] - V[T[:, 0]]))
        if np.all(area <= 1.3 * target):
            break
        out["triangle_max_area"] = np.minimum(area, target)[:, None]
        out = triangle.triangulate(out, f"rpq{MIN_ANGLE:g}YYa")
    V, T = out["vertices"], out["triangles"].astype(np.int64)
    e1, e2 = V[T[:, 1]] - V[T[:, 0]], V[T[:, 2]] - V[T[:, 0]]
    cw = np.cross(e1, e2) < 0
    T[cw] = T[cw][:, [0, 2, 1]]
    return np.column_stack([V, np.zeros(len(V))]), T
