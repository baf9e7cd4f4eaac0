"""Registering and fusing several partial scans of one object.

Each further scan is aligned to the first: global registration (FPFH features matched by
RANSAC, Rusu et al. 2009) on voxel-downsampled copies, then point-to-plane ICP (Chen &
Medioni 1992) on the full clouds, both as implemented by open3d.  Fusion concatenates the
aligned vertices (and faces) in argument order, so that "input vertex order" of the fused
scan is scan 1's vertices, then scan 2's, and so on.

References
----------
Rusu, R. B., Blodow, N. & Beetz, M. (2009). Fast point feature histograms (FPFH) for 3D
registration. ICRA, 3212-3217. doi:10.1109/ROBOT.2009.5152473
Chen, Y. & Medioni, G. (1992). Object modelling by registration of multiple range images.
Image and Vision Computing 10(3), 145-155. doi:10.1016/0262-8856(92)90066-C
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .io import RawScan

__all__ = ["Registration", "register_pair", "fuse_scans"]


@dataclass(frozen=True)
class Registration:
    """Rigid transform taking a source scan onto the target.

    Attributes
    ----------
    transform : (4, 4) float ndarray
        Homogeneous matrix, mm.
    fitness : float
        Fraction of source points with a target point within the ICP distance.
    rmse_mm : float
        RMS distance of those correspondences, mm.
    """

    transform: np.ndarray
    fitness: float
    rmse_mm: float

    def apply(self, points: np.ndarray) -> np.ndarray:
        """Transform (n, 3) points."""
        T = self.transform
        return np.asarray(points, float) @ T[:3, :3].T + T[:3, 3]


def _cloud(P, voxel):
    import open3d as o3d

    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(P, float)))
    pc = pc.voxel_down_sample(voxel)
    pc.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=2.5 * voxel, max_nn=30))
    return pc


def register_pair(source: np.ndarray, target: np.ndarray, voxel: float | None = None,
                  seed: int = 0) -> Registration:
    """Align a partial scan to another with overlap (global RANSAC on FPFH, then ICP).

    Parameters
    ----------
    source, target : (n, 3), (m, 3) float ndarray, mm
    voxel : float, optional
        Downsampling voxel of the global stage, mm; default 1/60 of the target's extent.
    seed : int
        Seeds open3d's RANSAC.

    Returns
    -------
    Registration
    """
    import open3d as o3d

    reg = o3d.pipelines.registration
    src = np.asarray(source, float)
    tgt = np.asarray(target, float)
    if voxel is None:
        voxel = float(np.ptp(tgt, axis=0).max()) / 60.0
    o3d.utility.random.seed(seed)
    s, t = _cloud(src, voxel), _cloud(tgt, voxel)
    feat = [reg.compute_fpfh_feature(c, o3d.geometry.KDTreeSearchParamHybrid(radius=5 * voxel, max_nn=100))
            for c in (s, t)]
    dist = 1.5 * voxel
    g = reg.registration_ransac_based_on_feature_matching(
        s, t, feat[0], feat[1], True, dist, reg.TransformationEstimationPointToPoint(False), 3,
        [reg.CorrespondenceCheckerBasedOnEdgeLength(0.9), reg.CorrespondenceCheckerBasedOnDistance(dist)],
        reg.RANSACConvergenceCriteria(200000, 0.999))
    fs, ft = _cloud(src, voxel / 3), _cloud(tgt, voxel / 3)
    icp = reg.registration_icp(fs, ft, voxel, g.transformation, reg.TransformationEstimationPointToPlane(),
                               reg.ICPConvergenceCriteria(max_iteration=60))
    icp = reg.registration_icp(fs, ft, voxel / 3, icp.transformation,
                               reg.TransformationEstimationPointToPlane(),
                               reg.ICPConvergenceCriteria(max_iteration=60))
    return Registration(np.asarray(icp.transformation).copy(), float(icp.fitness), float(icp.inlier_rmse))


def fuse_scans(scans: list[RawScan], seed: int = 0) -> tuple[RawScan, list[Registration]]:
    """Align scans 2..k onto scan 1 and concatenate them.

    Parameters
    ----------
    scans : list of RawScan
        Uncleaned scans; NaN vertices are carried along (they stay NaN).
    seed : int

    Returns
    -------
    fused : RawScan
        Vertices of scan 1, then the aligned vertices of scan 2, ...; faces offset
        accordingly (None unless every scan has faces).
    registrations : list of Registration
        One per scan (identity for the first).
    """
    if not scans:
        raise ValueError("no scans to fuse")
    base = scans[0].vertices
    okb = np.all(np.isfinite(base), axis=1)
    regs = [Registration(np.eye(4), 1.0, 0.0)]
    Vs, Fs = [base], []
    offset = 0
    for k, sc in enumerate(scans):
        if k:
            ok = np.all(np.isfinite(sc.vertices), axis=1)
            r = register_pair(sc.vertices[ok], base[okb], seed=seed)
            regs.append(r)
            Vs.append(r.apply(sc.vertices))
        if sc.faces is not None:
            Fs.append(sc.faces + offset)
        offset += len(sc.vertices)
    F = np.vstack(Fs) if len(Fs) == len(scans) else None
    return RawScan(np.vstack(Vs), F, scans[0].path), regs
