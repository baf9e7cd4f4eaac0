"""Registering and fusing several partial scans of one object.

Each further scan is aligned to the first: global registration (FPFH features matched by
RANSAC, Rusu et al. 2009) on voxel-downsampled copies, then point-to-plane ICP (Chen &
Medioni 1992) on the full clouds, both as implemented by open3d.  Fusion concatenates the
aligned vertices (and faces) in argument order, so that "input vertex order" of the fused
scan is scan 1's vertices, then scan 2's, and so on.

A registration can be wrong and still look good: an accordion is self-similar (sliding it
along its arc by two faces, or turning it by 180 deg, maps it nearly onto itself), so the
features of a partial view match several places.  Measured on two overlapping views of a
generated accordion (N=9, w=10, l=30, R=80 mm, each view 70% or 85% of the length): every
single RANSAC run ended 18-52 mm away from the truth in most seeds, with the higher ICP
fitness (0.85-0.88 against the true alignment's 0.86).  So each pair is registered
``N_HYPOTHESES`` times from independent RANSAC seeds and the answer is checked:

* the best alignment must fit: its ICP RMS distance below half the final ICP distance
  (random correspondences spread over the whole distance give ~0.6 of it; a bumpy sheet
  with 10 mm of overlap, 80 mm wide: 0.32 mm against 0.44 mm, every seed wrong);
* the plausible alignments (fitness >= ``PLAUSIBLE_FITNESS`` x the best) must agree (the
  source points moved by < ``AGREE_VOXELS`` voxels between them), unless one of them fits
  ``CLEAR_RMS_RATIO`` x more closely than every other (the 85% accordion views: RMS 0.040
  against 0.213 mm for the wrong slide).

Otherwise :func:`fuse_scans` raises :class:`RegistrationError` (analyze-scan: exit 3)
rather than fuse the scans in a wrong place.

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

__all__ = ["Registration", "RegistrationError", "register_pair", "fuse_scans"]

#: Independent RANSAC runs per pair.
N_HYPOTHESES = 6
#: An alignment is plausible when its ICP fitness is at least this fraction of the best.
PLAUSIBLE_FITNESS = 0.8
#: Two alignments agree when the source points move by less than this many voxels between them.
AGREE_VOXELS = 1.0
#: A plausible alignment wins over its rivals when its RMS distance is this many times smaller.
CLEAR_RMS_RATIO = 3.0
#: The best alignment fits when its RMS distance is below this fraction of the ICP distance.
MAX_RMS_FRACTION = 0.5


class RegistrationError(ValueError):
    """The scans cannot be aligned with confidence (no fit, or several equally good ones)."""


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
    icp_distance_mm : float
        The final ICP correspondence distance, mm.
    n_hypotheses : int
        RANSAC runs made.
    n_distinct : int
        Distinct plausible alignments among them (1: they agree).
    rival_mm : float
        Median distance the source points move between this alignment and the nearest
        distinct plausible rival, mm (nan without a rival).
    problem : str or None
        Why the alignment cannot be trusted, or None.
    """

    transform: np.ndarray
    fitness: float
    rmse_mm: float
    icp_distance_mm: float = float("nan")
    n_hypotheses: int = 1
    n_distinct: int = 1
    rival_mm: float = float("nan")
    problem: str | None = None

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
                  seed: int = 0, n_hypotheses: int = N_HYPOTHESES) -> Registration:
    """Align a partial scan to another with overlap (global RANSAC on FPFH, then ICP), from
    ``n_hypotheses`` independent RANSAC runs, and check that the answer is unique.

    Parameters
    ----------
    source, target : (n, 3), (m, 3) float ndarray, mm
    voxel : float, optional
        Downsampling voxel of the global stage, mm; default 1/60 of the target's extent.
    seed : int
        Seed of the first RANSAC run (the others use seed + 1, ...).
    n_hypotheses : int

    Returns
    -------
    Registration
        The plausible alignment with the lowest RMS distance, with ``problem`` set when it
        cannot be trusted (see the module notes).
    """
    import open3d as o3d

    reg = o3d.pipelines.registration
    src = np.asarray(source, float)
    tgt = np.asarray(target, float)
    if voxel is None:
        voxel = float(np.ptp(tgt, axis=0).max()) / 60.0
    s, t = _cloud(src, voxel), _cloud(tgt, voxel)
    feat = [reg.compute_fpfh_feature(c, o3d.geometry.KDTreeSearchParamHybrid(radius=5 * voxel, max_nn=100))
            for c in (s, t)]
    fs, ft = _cloud(src, voxel / 3), _cloud(tgt, voxel / 3)
    dist = 1.5 * voxel
    hyps = []
    for k in range(max(1, int(n_hypotheses))):
        o3d.utility.random.seed(seed + k)
        g = reg.registration_ransac_based_on_feature_matching(
            s, t, feat[0], feat[1], True, dist, reg.TransformationEstimationPointToPoint(False), 3,
            [reg.CorrespondenceCheckerBasedOnEdgeLength(0.9), reg.CorrespondenceCheckerBasedOnDistance(dist)],
            reg.RANSACConvergenceCriteria(200000, 0.999))
        icp = reg.registration_icp(fs, ft, voxel, g.transformation, reg.TransformationEstimationPointToPlane(),
                                   reg.ICPConvergenceCriteria(max_iteration=60))
        icp = reg.registration_icp(fs, ft, voxel / 3, icp.transformation,
                                   reg.TransformationEstimationPointToPlane(),
                                   reg.ICPConvergenceCriteria(max_iteration=60))
        hyps.append((np.asarray(icp.transformation).copy(), float(icp.fitness), float(icp.inlier_rmse)))
    return _choose(hyps, np.asarray(fs.points), voxel, voxel / 3)


def _choose(hyps, probe, voxel, icp_distance) -> Registration:
    """The trustworthy alignment among RANSAC+ICP hypotheses [(T, fitness, rmse)], or the best
    with ``problem`` set."""
    def moved(Ta, Tb):
        pa = probe @ Ta[:3, :3].T + Ta[:3, 3]
        pb = probe @ Tb[:3, :3].T + Tb[:3, 3]
        return float(np.median(np.linalg.norm(pa - pb, axis=1)))

    best_fit = max(h[1] for h in hyps)
    plausible = [h for h in hyps if h[1] > 0 and h[1] >= PLAUSIBLE_FITNESS * best_fit]
    clusters = []  # one representative (the lowest RMS) per group of agreeing alignments
    for h in sorted(plausible, key=lambda h: h[2]):
        if all(moved(h[0], c[0]) >= AGREE_VOXELS * voxel for c in clusters):
            clusters.append(h)
    if not clusters:
        T, f, r = max(hyps, key=lambda h: h[1])
        return Registration(T, f, r, icp_distance, len(hyps), 0, float("nan"),
                            "no alignment has any overlap with the first scan")
    lowest = clusters[0][2]
    rivals = [c for c in clusters[1:] if c[2] < CLEAR_RMS_RATIO * max(lowest, 1e-12)]
    T, f, r = clusters[0]
    rival = min((moved(T, c[0]) for c in clusters[1:]), default=float("nan"))
    problem = None
    if r > MAX_RMS_FRACTION * icp_distance:
        problem = (f"no alignment fits: the best leaves {r:.3g} mm RMS between the scans (random "
                   f"correspondences within the {icp_distance:.3g} mm ICP distance give ~{0.6 * icp_distance:.2g})")
    elif rivals:
        problem = (f"{len(rivals) + 1} different alignments fit about equally well (fitness "
                   f"{', '.join(f'{c[1]:.2f}' for c in [clusters[0]] + rivals)}, RMS "
                   f"{', '.join(f'{c[2]:.3g}' for c in [clusters[0]] + rivals)} mm; {rival:.1f} mm apart): "
                   "the overlap is self-similar")
    return Registration(T, f, r, icp_distance, len(hyps), len(clusters), rival, problem)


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

    Raises
    ------
    RegistrationError
        When a scan cannot be aligned with confidence (``Registration.problem``).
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
            if r.problem:
                raise RegistrationError(f"scan {k + 1} cannot be aligned to scan 1 with confidence: {r.problem}; "
                                        "give scans with more overlap, or with markers, or fuse them beforehand")
            regs.append(r)
            Vs.append(r.apply(sc.vertices))
        if sc.faces is not None:
            Fs.append(sc.faces + offset)
        offset += len(sc.vertices)
    F = np.vstack(Fs) if len(Fs) == len(scans) else None
    return RawScan(np.vstack(Vs), F, scans[0].path), regs
