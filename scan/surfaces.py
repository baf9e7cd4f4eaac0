"""Analytic test surfaces with exact curvatures: sphere, cylinder, torus, saddle.

Each generator returns a :class:`AnalyticSurface` triangle mesh (mm) with outward unit
normals and the exact H = (k1 + k2)/2, K, k1 >= k2 at every vertex, in the sign
convention of ``shared/CONVENTIONS.md`` (sphere with outward normals: H = +1/R).
Noise, when asked, moves vertices along their normal (seeded generator).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["AnalyticSurface", "sphere", "cylinder", "torus", "saddle", "grid_faces"]


@dataclass(frozen=True)
class AnalyticSurface:
    """A triangle mesh with its exact curvatures.

    Attributes
    ----------
    vertices : (n, 3) float ndarray, mm
    faces : (m, 3) int ndarray
    normals : (n, 3) float ndarray
        Exact unit normals (before noise).
    H, K, k1, k2 : (n,) float ndarray
        Exact curvatures, 1/mm and 1/mm^2.
    boundary_distance : (n,) float ndarray, mm
        Geodesic-ish distance to the open boundary (inf for closed surfaces).
    name : str
    """

    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    H: np.ndarray
    K: np.ndarray
    k1: np.ndarray
    k2: np.ndarray
    boundary_distance: np.ndarray
    name: str


def grid_faces(nu: int, nv: int, wrap_u: bool = False, wrap_v: bool = False) -> np.ndarray:
    """Triangles of an nu x nv vertex grid (index i * nv + j), optionally periodic."""
    iu = np.arange(nu if wrap_u else nu - 1)
    iv = np.arange(nv if wrap_v else nv - 1)
    I, J = np.meshgrid(iu, iv, indexing="ij")
    I, J = I.ravel(), J.ravel()
    a = I * nv + J
    b = ((I + 1) % nu) * nv + J
    c = ((I + 1) % nu) * nv + (J + 1) % nv
    d = I * nv + (J + 1) % nv
    return np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])]).astype(np.int64)


def _noisy(V, Nrm, noise, rng):
    if noise > 0:
        rng = np.random.default_rng(0) if rng is None else rng
        V = V + noise * rng.standard_normal(len(V))[:, None] * Nrm
    return V


def sphere(R: float = 50.0, n: int = 20000, *, noise: float = 0.0, rng=None) -> AnalyticSurface:
    """Closed sphere of radius R (Fibonacci points, convex-hull triangles)."""
    from scipy.spatial import ConvexHull

    i = np.arange(n) + 0.5
    z = 1 - 2 * i / n
    phi = i * math.pi * (3 - math.sqrt(5))
    s = np.sqrt(1 - z * z)
    U = np.column_stack([s * np.cos(phi), s * np.sin(phi), z])
    F = ConvexHull(U).simplices.astype(np.int64)
    # orient outward
    c = U[F].mean(axis=1)
    nf = np.cross(U[F[:, 1]] - U[F[:, 0]], U[F[:, 2]] - U[F[:, 0]])
    flip = np.einsum("ij,ij->i", nf, c) < 0
    F[flip] = F[flip][:, ::-1]
    V = _noisy(R * U, U, noise, rng)
    one = np.ones(n)
    return AnalyticSurface(V, F, U, one / R, one / R**2, one / R, one / R, np.full(n, np.inf), "sphere")


def _grid_counts(n: int, aspect: float) -> tuple[int, int]:
    nv = max(4, int(round(math.sqrt(n / aspect))))
    nu = max(4, int(round(n / nv)))
    return nu, nv


def cylinder(R: float = 50.0, length: float = 150.0, arc_deg: float = 180.0, n: int = 20000, *,
             noise: float = 0.0, rng=None) -> AnalyticSurface:
    """Open cylindrical patch (angle ``arc_deg``, axis z, ``length``): H = 1/(2R), K = 0."""
    arc = math.radians(arc_deg)
    nu, nv = _grid_counts(n, arc * R / length)
    u = np.linspace(-arc / 2, arc / 2, nu)
    zz = np.linspace(-length / 2, length / 2, nv)
    U, Z = np.meshgrid(u, zz, indexing="ij")
    U, Z = U.ravel(), Z.ravel()
    Nrm = np.column_stack([np.cos(U), np.sin(U), np.zeros_like(U)])
    V = np.column_stack([R * np.cos(U), R * np.sin(U), Z])
    bd = np.minimum(R * (arc / 2 - np.abs(U)), length / 2 - np.abs(Z))
    nn = len(V)
    V = _noisy(V, Nrm, noise, rng)
    return AnalyticSurface(V, grid_faces(nu, nv), Nrm, np.full(nn, 0.5 / R), np.zeros(nn),
                           np.full(nn, 1 / R), np.zeros(nn), bd, "cylinder")


def torus(R: float = 50.0, r: float = 20.0, n: int = 20000, *, noise: float = 0.0,
          rng=None) -> AnalyticSurface:
    """Closed torus, major radius R, minor radius r, outward normals."""
    nu, nv = _grid_counts(n, R / r)
    u = np.linspace(0, 2 * math.pi, nu, endpoint=False)
    v = np.linspace(0, 2 * math.pi, nv, endpoint=False)
    U, W = np.meshgrid(u, v, indexing="ij")
    U, W = U.ravel(), W.ravel()
    Nrm = np.column_stack([np.cos(W) * np.cos(U), np.cos(W) * np.sin(U), np.sin(W)])
    V = np.column_stack([(R + r * np.cos(W)) * np.cos(U), (R + r * np.cos(W)) * np.sin(U), r * np.sin(W)])
    ka = np.full(len(V), 1.0 / r)
    kb = np.cos(W) / (R + r * np.cos(W))
    V = _noisy(V, Nrm, noise, rng)
    return AnalyticSurface(V, grid_faces(nu, nv, True, True), Nrm, 0.5 * (ka + kb), ka * kb,
                           np.maximum(ka, kb), np.minimum(ka, kb), np.full(len(V), np.inf), "torus")


def saddle(a: float = 50.0, half: float = 40.0, n: int = 20000, *, noise: float = 0.0,
           rng=None) -> AnalyticSurface:
    """Monge patch z = (x^2 - y^2) / (2 a) on [-half, half]^2, normals towards +z."""
    nu, nv = _grid_counts(n, 1.0)
    x = np.linspace(-half, half, nu)
    X, Y = np.meshgrid(x, np.linspace(-half, half, nv), indexing="ij")
    X, Y = X.ravel(), Y.ravel()
    fx, fy = X / a, -Y / a
    fxx, fyy, fxy = 1 / a, -1 / a, 0.0
    g = 1 + fx**2 + fy**2
    Nrm = np.column_stack([-fx, -fy, np.ones_like(X)]) / np.sqrt(g)[:, None]
    # normals up (+z) and the surface bending up along x: bends towards the normal there -> k < 0
    K = (fxx * fyy - fxy**2) / g**2
    H = -((1 + fy**2) * fxx - 2 * fx * fy * fxy + (1 + fx**2) * fyy) / (2 * g**1.5)
    disc = np.sqrt(np.maximum(H**2 - K, 0))
    V = np.column_stack([X, Y, (X**2 - Y**2) / (2 * a)])
    bd = half - np.maximum(np.abs(X), np.abs(Y))
    V = _noisy(V, Nrm, noise, rng)
    return AnalyticSurface(V, grid_faces(nu, nv), Nrm, H, K, H + disc, H - disc, bd, "saddle")
