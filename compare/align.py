"""Alignment of a simulated shape to an experiment.

* Curves (photos): similarity Procrustes of two polylines resampled at equal arc
  length (Umeyama 1991), after projecting the simulated 3D crease on its SVD plane.
* Point sets (scans): an initial rigid (or similarity) transform from the central
  creases, refined by point-to-plane ICP (open3d).

References
----------
Umeyama, S. (1991). Least-squares estimation of transformation parameters between
two point patterns. IEEE TPAMI 13, 376-380. doi:10.1109/34.88573
Chen, Y. & Medioni, G. (1992). Object modelling by registration of multiple range
images. Image Vis. Comput. 10, 145-155. doi:10.1016/0262-8856(92)90066-C
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from accordion.plane import fit_plane
from accordion.polyline import arc_length, resample

__all__ = ["Similarity", "umeyama", "align_curves", "CurveAlignment", "align_scan"]


@dataclass(frozen=True)
class Similarity:
    """x -> s R x + t.

    Attributes
    ----------
    R : (d, d) float ndarray, a rotation (det +1)
    s : float
    t : (d,) float ndarray
    """

    R: np.ndarray
    s: float
    t: np.ndarray

    def apply(self, X: np.ndarray) -> np.ndarray:
        """Transform (n, d) points."""
        return self.s * np.asarray(X, float) @ self.R.T + self.t

    def matrix(self) -> np.ndarray:
        """(d+1, d+1) homogeneous matrix."""
        d = self.R.shape[0]
        M = np.eye(d + 1)
        M[:d, :d] = self.s * self.R
        M[:d, d] = self.t
        return M


def umeyama(src: np.ndarray, dst: np.ndarray, scale: bool = True) -> Similarity:
    """Least-squares similarity (or rigid) transform taking ``src`` onto ``dst``.

    Parameters
    ----------
    src, dst : (n, d) float ndarray
        Corresponding points.
    scale : bool
        Estimate a scale (similarity); False gives a rigid transform.

    Returns
    -------
    Similarity
    """
    A = np.asarray(src, float)
    B = np.asarray(dst, float)
    if A.shape != B.shape or A.ndim != 2 or A.shape[0] < A.shape[1]:
        raise ValueError(f"src and dst must be matching (n, d) arrays with n >= d, got {A.shape}, {B.shape}")
    ma, mb = A.mean(axis=0), B.mean(axis=0)
    A0, B0 = A - ma, B - mb
    C = B0.T @ A0 / len(A)
    U, S, Vt = np.linalg.svd(C)
    D = np.eye(A.shape[1])
    if np.linalg.det(U) * np.linalg.det(Vt) < 0:
        D[-1, -1] = -1
    R = U @ D @ Vt
    var_a = float(np.mean(np.sum(A0**2, axis=1)))
    s = float(np.trace(np.diag(S) @ D) / var_a) if scale and var_a > 0 else 1.0
    t = mb - s * R @ ma
    return Similarity(R, s, t)


@dataclass(frozen=True)
class CurveAlignment:
    """A simulated crease aligned onto an experimental one (2D).

    Attributes
    ----------
    transform : Similarity
        Takes the simulated crease (in its plane, mm) to the experiment's frame.
    sim_aligned : (n, 2) float ndarray
        Closest points of the aligned simulated crease to ``exp_resampled``.
    exp_resampled : (n, 2) float ndarray
    s : (n,) float ndarray
        Arc length along the experimental crease (its units).
    residual : (n,) float ndarray
        Signed distance of each experimental point to the aligned simulated crease,
        along the latter's normal (closest point).
    rms : float
    reversed : bool
        Whether the simulated crease was traversed backwards to match.
    """

    transform: Similarity
    sim_aligned: np.ndarray
    exp_resampled: np.ndarray
    s: np.ndarray
    residual: np.ndarray
    rms: float
    reversed: bool


def _to_plane(P: np.ndarray) -> np.ndarray:
    P = np.asarray(P, float)
    if P.shape[1] == 2:
        return P
    return fit_plane(P).project(P)


def align_curves(sim: np.ndarray, exp: np.ndarray, *, n: int = 400, scale: bool = True) -> CurveAlignment:
    """Procrustes-align a simulated crease to an experimental one.

    Parameters
    ----------
    sim : (m, 2) or (m, 3) float ndarray
        Simulated central crease (3D points are projected on their SVD plane).
    exp : (k, 2) float ndarray
        Experimental crease (e.g. photo px, or mm).
    n : int
        Resampling count (both curves at n points equally spaced in arc length).
    scale : bool
        Similarity (True) or rigid (False).  With a photo in px, use True: the scale
        then converts mm to px.

    Returns
    -------
    CurveAlignment
        Both orientations of the simulated crease are tried (and both mirror images,
        since a projection may flip the plane's handedness); the best is kept.
    """
    S = resample(_to_plane(sim), n)
    E = resample(np.asarray(exp, float)[:, :2], n)
    best = None
    for rev in (False, True):
        for mirror in (False, True):
            A = S[::-1] if rev else S
            A = A * [1, -1] if mirror else A
            T = umeyama(A, E, scale=scale)
            Y = T.apply(A)
            r = float(np.sqrt(np.mean(np.sum((Y - E) ** 2, axis=1))))
            if best is None or r < best[0]:
                best = (r, T, Y, rev, mirror)
    r, T, Y, rev, mirror = best
    A = (S[::-1] if rev else S) * ([1, -1] if mirror else [1, 1])
    # Refine by ICP on closest points (the two curves need not cover the same extent:
    # a photographed crease loses a few px at its ends).
    from scipy.spatial import cKDTree

    Ad = resample(A, 20 * n)
    tree = cKDTree(T.apply(Ad))
    for _ in range(30):
        _, j = tree.query(E)
        T_new = umeyama(Ad[j], E, scale=scale)
        Yd = T_new.apply(Ad)
        moved = float(np.abs(Yd - T.apply(Ad)).max())
        T = T_new
        tree = cKDTree(Yd)
        if moved < 1e-9 * (1 + float(np.abs(E).max())):
            break
    _, j = tree.query(E)
    Yd = T.apply(Ad)
    Y = Yd[j]
    tang = np.gradient(Yd, axis=0)[j]
    tang /= np.maximum(np.linalg.norm(tang, axis=1, keepdims=True), 1e-12)
    nrm = np.column_stack([-tang[:, 1], tang[:, 0]])
    res = np.einsum("ij,ij->i", E - Y, nrm)
    r = float(np.sqrt(np.mean(res**2)))
    if mirror:
        # Express the mirror as part of the transform: x -> s R (M x) + t, M = diag(1, -1).
        T = Similarity(T.R @ np.diag([1.0, -1.0]), T.s, T.t)
    return CurveAlignment(T, Y, E, arc_length(E), res, r, rev)


def align_scan(
    sim_vertices: np.ndarray,
    sim_faces: np.ndarray,
    sim_crease: np.ndarray,
    scan_points: np.ndarray,
    scan_crease: np.ndarray,
    *,
    similarity: bool = False,
    n_samples: int = 60000,
    seed: int = 0,
) -> dict:
    """Register a simulated sheet onto a scan and measure their distance.

    Initialised by matching the central creases (Umeyama on both creases resampled
    at equal arc length, both directions tried), refined by point-to-plane ICP
    (open3d) of points sampled on the simulated surface onto the scan; a similarity
    (scale) is estimated only with ``similarity``.

    Parameters
    ----------
    sim_vertices : (n, 3) float ndarray, mm
    sim_faces : (m, 3) int ndarray
    sim_crease : (k, 3) float ndarray, mm
    scan_points : (p, 3) float ndarray, mm
        Scan vertices (NaN rows are ignored).
    scan_crease : (q, 3) float ndarray, mm
    similarity : bool
    n_samples : int
        Points sampled on the simulated surface.

    Returns
    -------
    dict
        ``transform`` (4x4, sim -> scan), ``scale``, ``rms_mm``, ``median_mm``,
        ``p95_mm`` (distances of the scan points to the registered simulated surface,
        along the normal of its nearest surface sample),
        ``deviation_mm`` (p,) with NaN for ignored points, ``icp_fitness``.
    """
    import open3d as o3d
    import trimesh
    from scipy.spatial import cKDTree

    S = resample(np.asarray(sim_crease, float), 200)
    E = resample(np.asarray(scan_crease, float), 200)
    best = None
    for A in (S, S[::-1]):
        T = umeyama(A, E, scale=similarity)
        r = float(np.sqrt(np.mean(np.sum((T.apply(A) - E) ** 2, axis=1))))
        if best is None or r < best[0]:
            best = (r, T)
    T0 = best[1]
    mesh = trimesh.Trimesh(np.asarray(sim_vertices, float), np.asarray(sim_faces, int), process=False)
    samples, face_idx = trimesh.sample.sample_surface(mesh, n_samples, seed=seed)
    normals = np.asarray(mesh.face_normals)[face_idx]
    P = np.asarray(scan_points, float)
    ok = np.all(np.isfinite(P), axis=1)
    src = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(T0.apply(samples)))
    dst = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(P[ok]))
    spacing = float(np.median(cKDTree(P[ok]).query(P[ok][:: max(1, ok.sum() // 5000)], k=2)[0][:, 1]))
    dst.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=6 * spacing, max_nn=30))
    est = o3d.pipelines.registration.TransformationEstimationPointToPlane()
    reg = o3d.pipelines.registration.registration_icp(
        src, dst, max(10 * spacing, 1.0), np.eye(4), est,
        o3d.pipelines.registration.ICPConvergenceCriteria(max_iteration=60))
    M = np.asarray(reg.transformation) @ T0.matrix()
    moved = samples @ M[:3, :3].T + M[:3, 3]
    moved_n = normals @ M[:3, :3].T
    moved_n /= np.maximum(np.linalg.norm(moved_n, axis=1, keepdims=True), 1e-12)
    # distance to the surface: along the normal of the nearest surface sample (the
    # sample spacing, ~0.4 mm here, would otherwise set a floor on the distance)
    _, j = cKDTree(moved).query(P[ok])
    dev = np.full(len(P), np.nan)
    dev[ok] = np.abs(np.einsum("ij,ij->i", P[ok] - moved[j], moved_n[j]))
    d = dev[ok]
    return {"transform": M.tolist(), "scale": float(np.cbrt(abs(np.linalg.det(M[:3, :3])))),
            "rms_mm": float(np.sqrt(np.mean(d**2))), "median_mm": float(np.median(d)),
            "p95_mm": float(np.percentile(d, 95)), "deviation_mm": dev, "icp_fitness": float(reg.fitness),
            "crease_init_rms_mm": best[0]}
