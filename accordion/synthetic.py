"""Generated curves with known ground truth, for tests, benchmarks and sample data.

Every generator takes a ``numpy.random.Generator`` (seeded by the caller) and
returns the points together with the exact values they were built from.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["arc_points", "KinkedCrease", "kinked_crease", "rotation_matrix"]


def arc_points(
    R: float,
    arc_deg: float,
    n: int,
    *,
    noise: float = 0.0,
    outlier_fraction: float = 0.0,
    outlier_range: tuple[float, float] = (10.0, 60.0),
    center: tuple[float, float] = (0.0, 0.0),
    start_deg: float = 0.0,
    rng: np.random.Generator | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Points on a circular arc with Gaussian noise and one-sided radial outliers.

    Parameters
    ----------
    R : float
        Radius.
    arc_deg : float
        Subtended angle, degrees (360 = full circle, end point not repeated).
    n : int
        Number of points, evenly spaced in angle.
    noise : float
        Standard deviation of isotropic Gaussian noise, same unit as R.
    outlier_fraction : float
        Fraction of points displaced radially outwards by a uniform amount in
        ``outlier_range`` (like glare or the sheet's sides above the crease).
    center : (2,) float
    start_deg : float
        Angle of the arc's mid point, degrees.
    rng : numpy.random.Generator

    Returns
    -------
    points : (n, 2) float ndarray
    is_outlier : (n,) bool ndarray
    """
    rng = np.random.default_rng(0) if rng is None else rng
    half = math.radians(arc_deg) / 2
    endpoint = arc_deg < 360
    t = np.linspace(-half, half, n, endpoint=endpoint) + math.radians(start_deg)
    radial = np.column_stack([np.cos(t), np.sin(t)])
    P = np.asarray(center, float) + R * radial
    if noise > 0:
        P = P + noise * rng.standard_normal(P.shape)
    out = np.zeros(n, bool)
    k = int(round(outlier_fraction * n))
    if k:
        idx = rng.choice(n, k, replace=False)
        out[idx] = True
        P[idx] += rng.uniform(*outlier_range, size=(k, 1)) * radial[idx]
    return P, out


def rotation_matrix(axis: np.ndarray, angle: float) -> np.ndarray:
    """3x3 rotation by ``angle`` (radians) about ``axis`` (Rodrigues' formula)."""
    a = np.asarray(axis, float)
    a = a / np.linalg.norm(a)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


@dataclass(frozen=True)
class KinkedCrease:
    """An idealised central crease: N+1 straight segments of length w whose end
    points lie on a circle of radius ``R_vertex``, turning by ``phi`` at each vertex.

    Attributes
    ----------
    points : (n, d) float ndarray
        Dense samples (with noise), ordered from one end to the other.
    vertices : (N, d) float ndarray
        The N interior vertices (noise-free).
    ends : (2, d) float ndarray
    N, w, phi, R_vertex : ground truth
    normal : (3,) float ndarray or None
        Plane normal (3D output).
    towards : (d,) float ndarray
        Direction from the crease's middle towards the circle's centre (the free
        edges of an arch): the positive-curvature side.
    """

    points: np.ndarray
    vertices: np.ndarray
    ends: np.ndarray
    N: int
    w: float
    phi: float
    R_vertex: float
    normal: np.ndarray | None
    towards: np.ndarray

    @property
    def kappa_discrete(self) -> float:
        """Exact Eq. 1 of this crease: N phi / ((N+1) w)."""
        return self.N * self.phi / ((self.N + 1) * self.w)


def kinked_crease(
    N: int,
    w: float,
    phi: float,
    *,
    samples_per_segment: int = 50,
    noise: float = 0.0,
    dim: int = 2,
    rotation: np.ndarray | None = None,
    offset: np.ndarray | None = None,
    rng: np.random.Generator | None = None,
) -> KinkedCrease:
    """Build an idealised accordion crease (an arch in the x-y plane before rotation).

    Parameters
    ----------
    N : int
        Number of vertices.
    w : float
        Segment (face) width, mm.
    phi : float
        Turning angle at each vertex, radians (> 0 bends towards -y: an arch).
    samples_per_segment : int
    noise : float
        Isotropic Gaussian noise on the dense samples, mm.
    dim : {2, 3}
    rotation : (3, 3) float ndarray, optional
        Applied to 3D output (random pose).
    offset : (dim,) float ndarray, optional
    rng : numpy.random.Generator

    Returns
    -------
    KinkedCrease
    """
    rng = np.random.default_rng(0) if rng is None else rng
    M = N + 1
    if phi == 0:
        xs = (np.arange(M + 1) - M / 2) * w
        V = np.column_stack([xs, np.zeros_like(xs)])
        Rv = math.inf
    else:
        Rv = w / (2 * math.sin(phi / 2))
        ang = (np.arange(M + 1) - M / 2) * phi
        V = np.column_stack([Rv * np.sin(ang), Rv * np.cos(ang) - Rv])
    dense = [np.linspace(V[i], V[i + 1], samples_per_segment, endpoint=False) for i in range(M)]
    P = np.vstack(dense + [V[-1:]])
    towards = np.array([0.0, -1.0])
    normal = None
    if dim == 3:
        P = np.column_stack([P, np.zeros(len(P))])
        V = np.column_stack([V, np.zeros(len(V))])
        towards = np.array([0.0, -1.0, 0.0])
        normal = np.array([0.0, 0.0, 1.0])
        if rotation is not None:
            P, V = P @ rotation.T, V @ rotation.T
            towards, normal = rotation @ towards, rotation @ normal
    elif dim != 2:
        raise ValueError(f"dim must be 2 or 3, got {dim}")
    if offset is not None:
        P, V = P + offset, V + offset
    if noise > 0:
        P = P + noise * rng.standard_normal(P.shape)
    return KinkedCrease(
        points=P, vertices=V[1:-1], ends=V[[0, -1]], N=N, w=w, phi=phi, R_vertex=Rv,
        normal=normal, towards=towards,
    )


@dataclass(frozen=True)
class IdealAccordion:
    """An idealised folded accordion as a triangle mesh, with its ground truth.

    The central crease is a :class:`KinkedCrease` in the X-Y plane (Y up); each of
    the 2(N+1) faces hangs from a crease segment towards the free edges (-Y side of
    an arch) and towards +Z or -Z (the two halves of the sheet), so a camera on the
    +Z axis sees the crease as the outer silhouette on the side opposite the free
    edges.

    Attributes
    ----------
    vertices : (n, 3) float ndarray, mm
    faces : (m, 3) int ndarray
    face_side : (m,) int ndarray
        +1 / -1: which half of the sheet (Z > 0 / Z < 0) each triangle belongs to.
    crease : KinkedCrease
        The central crease (3D, Z = 0).
    free_edge_depth : float
        Projected depth of the faces below the crease, mm.
    bowl : bool
        True when the crease bends away from the free edges (negative curvature).
    """

    vertices: np.ndarray
    faces: np.ndarray
    face_side: np.ndarray
    crease: KinkedCrease
    free_edge_depth: float
    bowl: bool


def ideal_accordion_mesh(
    N: int,
    w: float,
    l: float,
    phi: float,
    *,
    half_angle: float = math.radians(45),
    bowl: bool = False,
    max_depth_fraction: float = 0.7,
) -> IdealAccordion:
    """Build an idealised folded accordion (for rendering photos and scans).

    Parameters
    ----------
    N, w, phi : see :func:`kinked_crease`; ``phi`` > 0.
    l : float
        Face length, mm.
    half_angle : float
        Half the V opening of the two halves, radians.
    bowl : bool
        Mirror the crease so that it bends away from the free edges.
    max_depth_fraction : float
        For an arch the faces' projected depth is capped at this fraction of the
        vertex radius, so that strongly curved arches do not fold through their
        centre.

    Returns
    -------
    IdealAccordion
    """
    c2 = kinked_crease(N, w, abs(phi), samples_per_segment=200)
    V2 = np.vstack([c2.ends[:1], c2.vertices, c2.ends[1:]])
    P2 = c2.points.copy()
    if bowl:
        V2 = V2 * [1, -1]
        P2 = P2 * [1, -1]
    depth = l * math.cos(half_angle)
    if not bowl and math.isfinite(c2.R_vertex):
        depth = min(depth, max_depth_fraction * c2.R_vertex)
    side = l * math.sin(half_angle)
    # Unit directions towards the free edges at each crease vertex (-Y side):
    # bisector of the adjacent segment normals.
    seg = np.diff(V2, axis=0)
    seg /= np.linalg.norm(seg, axis=1, keepdims=True)
    nrm = np.column_stack([seg[:, 1], -seg[:, 0]])  # right normal of left-to-right travel
    nrm *= np.where(nrm[:, 1] <= 0, 1.0, -1.0)[:, None]  # point to -Y
    m = np.vstack([nrm[:1], nrm[:-1] + nrm[1:], nrm[-1:]])
    m /= np.linalg.norm(m, axis=1, keepdims=True)
    M = len(V2)
    verts = [np.column_stack([V2, np.zeros(M)])]
    for s in (+1, -1):
        verts.append(np.column_stack([V2 + depth * m, np.full(M, s * side)]))
    verts = np.vstack(verts)
    faces, sides = [], []
    for k, s in ((1, +1), (2, -1)):
        off = k * M
        for j in range(M - 1):
            faces += [[j, j + 1, off + j + 1], [j, off + j + 1, off + j]]
            sides += [s, s]
    crease3 = KinkedCrease(
        points=np.column_stack([P2, np.zeros(len(P2))]),
        vertices=np.column_stack([V2[1:-1], np.zeros(M - 2)]),
        ends=np.column_stack([V2[[0, -1]], np.zeros(2)]),
        N=N, w=w, phi=(-abs(phi) if bowl else abs(phi)), R_vertex=c2.R_vertex,
        normal=np.array([0.0, 0.0, 1.0]), towards=np.array([0.0, -1.0, 0.0]),
    )
    return IdealAccordion(verts, np.array(faces), np.array(sides), crease3, depth, bowl)
