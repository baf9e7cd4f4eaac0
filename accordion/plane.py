"""Best-fitting plane of 3D points by singular value decomposition.

The paper projects the simulated central crease on "the closest plane to the
three-dimensional coordinates of all the mesh points from the central crease"
found by SVD; :func:`fit_plane` is that step, shared by scan/ and sim/.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Plane", "fit_plane"]


@dataclass(frozen=True)
class Plane:
    """A plane fitted to points.

    Attributes
    ----------
    centroid : (3,) float ndarray
        Mean of the points (same units as the input).
    normal : (3,) float ndarray
        Unit normal: the right singular vector of the smallest singular value.
    basis : (2, 3) float ndarray
        Orthonormal in-plane axes u, v (largest, then second spread), with
        u x v = normal (right-handed).
    singular_values : (3,) float ndarray
        Singular values of the centred points, descending.
    rms : float
        Root-mean-square distance of the points to the plane.
    """

    centroid: np.ndarray
    normal: np.ndarray
    basis: np.ndarray
    singular_values: np.ndarray
    rms: float

    def project(self, points: np.ndarray) -> np.ndarray:
        """In-plane coordinates of points.

        Parameters
        ----------
        points : (n, 3) float ndarray

        Returns
        -------
        (n, 2) float ndarray
            Coordinates along ``basis[0]`` and ``basis[1]``.
        """
        points = np.asarray(points, dtype=float)
        return (points - self.centroid) @ self.basis.T

    def lift(self, uv: np.ndarray) -> np.ndarray:
        """3D points of in-plane coordinates (inverse of :meth:`project`).

        Parameters
        ----------
        uv : (n, 2) float ndarray

        Returns
        -------
        (n, 3) float ndarray
        """
        uv = np.asarray(uv, dtype=float)
        return self.centroid + uv @ self.basis

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Signed distances of points along the normal, (n,) float ndarray."""
        return (np.asarray(points, dtype=float) - self.centroid) @ self.normal


def fit_plane(points: np.ndarray) -> Plane:
    """Least-squares (orthogonal) plane through 3D points.

    Parameters
    ----------
    points : (n, 3) array_like, n >= 3
        Finite coordinates; any unit.

    Returns
    -------
    Plane

    Raises
    ------
    ValueError
        If points is not (n, 3) with n >= 3 finite rows, or all points are collinear
        (the plane is then undefined).

    Notes
    -----
    The normal is the right singular vector of the centred point matrix belonging
    to its smallest singular value; this minimises the sum of squared orthogonal
    distances (total least squares).  The normal's sign is fixed so that its
    largest-magnitude component is positive, which makes the result deterministic.
    """
    P = np.asarray(points, dtype=float)
    if P.ndim != 2 or P.shape[1] != 3:
        raise ValueError(f"points must be (n, 3), got shape {P.shape}")
    if P.shape[0] < 3:
        raise ValueError(f"a plane needs at least 3 points, got {P.shape[0]}")
    if not np.all(np.isfinite(P)):
        raise ValueError("points contain NaN or inf")
    c = P.mean(axis=0)
    Q = P - c
    _, s, Vt = np.linalg.svd(Q, full_matrices=False)
    scale = max(s[0], np.finfo(float).tiny)
    if s[1] <= 1e-12 * scale:
        raise ValueError("points are collinear: their plane is undefined")
    n = Vt[2]
    if n[np.argmax(np.abs(n))] < 0:
        n = -n
    u = Vt[0]
    v = np.cross(n, u)
    rms = float(np.sqrt(np.mean((Q @ n) ** 2)))
    return Plane(centroid=c, normal=n, basis=np.vstack([u, v]), singular_values=s, rms=rms)
