"""The paper's measurement of a crease curve, shared by photo/, scan/ and sim/.

"To recover the corresponding radius of curvature R, we measured the radius of the
best fitting arc to the projection of the central crease on a plane": points ->
SVD plane (3D input) -> geometric circle fit -> R, curvature and interval; plus
the vertices, their turning angles, the circle through the vertices (R_vertex) and
Eq. 1.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from .circle import CircleFit, fit_circle
from .plane import Plane, fit_plane
from .polyline import Segmentation, detect_vertices, kappa_discrete, segmentation_from_breaks

__all__ = ["CreaseMeasurement", "measure_crease", "curvature_profile", "STRAIGHT_ARC_DEG", "ZIGZAG_SIGMAS",
           "WIDE_R_INTERVAL"]

#: Below this subtended angle a crease is straight (rounding-level curvature).
STRAIGHT_ARC_DEG = 1e-6
#: A crease zig-zags (is no arc) when a turning angle against the others' sense is larger than
#: this many of its standard errors, than the mean turning angle and than rounding
#: (``STRAIGHT_ARC_DEG``) (:attr:`CreaseMeasurement.zigzag`).
ZIGZAG_SIGMAS = 3.0
#: A warning says so when R's 95% interval reaches farther than this fraction of R from it
#: (short creases: held-out scans of N = 3 sheets with 7-8 mm faces read R 1.2-3.0% off
#: with intervals of +-1-2.7%, benchmarks/results/scan_heldout.md).
WIDE_R_INTERVAL = 0.02


@dataclass(frozen=True)
class CreaseMeasurement:
    """Everything measured on one crease curve, in the units of the input points.

    Attributes
    ----------
    success : bool
    message : str
    fit : CircleFit
        Dense best-fit circle (the paper's R).
    curvature : float
        Signed 1/R: positive when the centre lies on the side of ``towards`` (for a
        crease: towards the free edges, so an arch is positive).
    curvature_ci95 : (2,) tuple of float
        Signed 95% interval of ``curvature``.
    R : float
        1/|curvature|; inf for a straight crease.
    R_ci95 : (2,) tuple of float
        95% interval of R; the upper end is inf when straight is not excluded.
    vertex_fit : CircleFit or None
        Circle through the detected vertices (R_vertex), None with < 3 vertices.
    segmentation : Segmentation or None
        The straight pieces and vertices, None when the curve is too short.
    turning_angles : (n_v,) float ndarray, radians
        Signed like ``curvature``.
    turning_angle_std : (n_v,) float ndarray, radians
    kappa_discrete : float or None
        Eq. 1, 1/(unit of w); None without N and w.
    plane : Plane or None
        SVD plane of 3D input, None for 2D input.
    points_2d : (n, 2) float ndarray
        The points in the plane frame (the input itself for 2D input).
    towards_2d : (2,) float ndarray
        The sign reference direction in the plane frame.
    warnings : tuple of str
    """

    success: bool
    message: str
    fit: CircleFit
    curvature: float = math.nan
    curvature_ci95: tuple = (math.nan, math.nan)
    R: float = math.nan
    R_ci95: tuple = (math.nan, math.nan)
    vertex_fit: CircleFit | None = None
    segmentation: Segmentation | None = None
    turning_angles: np.ndarray = field(default_factory=lambda: np.zeros(0))
    turning_angle_std: np.ndarray = field(default_factory=lambda: np.zeros(0))
    kappa_discrete: float | None = None
    plane: Plane | None = None
    points_2d: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    towards_2d: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    warnings: tuple = ()

    def __bool__(self) -> bool:
        return bool(self.success)

    @property
    def straight(self) -> bool:
        """True when a straight crease is not excluded: the 95% curvature interval
        contains 0, or the arc subtends less than 1e-6 deg (a flat sheet)."""
        if not self.success:
            return False
        lo, hi = self.curvature_ci95
        return bool((lo <= 0 <= hi) or self.fit.arc_angle_deg < STRAIGHT_ARC_DEG)

    @property
    def zigzag(self) -> bool:
        """True when the crease zig-zags instead of curving: some vertex turns against the
        sense of the others by more than ``ZIGZAG_SIGMAS`` standard errors, by more than
        the mean turning angle and by more than rounding (``STRAIGHT_ARC_DEG``).

        A curved accordion's vertices all turn the same way (the paper's dtheta_i, a few
        degrees each); a sheet whose transverse creases fold the central crease itself (seen
        in simulated states with long faces and few creases: N=5 l=60 w=10 t=0.3 with holes,
        turning angles +77, -78, +82, -78, +77 deg) does not curve, and a circle through it
        has no meaning: R is then reported as null (:meth:`to_dict`).
        """
        return bool(self.success) and _zigzag(self.turning_angles, self.turning_angle_std)

    @property
    def R_vertex(self) -> float | None:
        """Radius of the circle through the vertices, or None (also when the crease, or the
        vertices, are straight within their uncertainty: a flat sheet gave 5e11 mm)."""
        vf = self.vertex_fit
        if vf is None or not vf or self.straight or self.zigzag or vf.curvature_ci95[0] <= 0.0:
            return None
        return vf.radius

    @property
    def vertices_2d(self) -> np.ndarray:
        """(n_v, 2) vertices in the plane frame."""
        if self.segmentation is None:
            return np.zeros((0, 2))
        return self.segmentation.vertices

    def to_dict(self, unit: str = "mm", scale: float = 1.0) -> dict:
        """JSON-ready numbers with keys named for ``unit`` (``shared/CONVENTIONS.md``).

        Parameters
        ----------
        unit : str
            Suffix of length keys ('mm', 'px').
        scale : float
            Factor from input units to ``unit`` (e.g. 1 / px_per_mm).
        """
        f = self.fit
        ci = self.R_ci95
        cci = self.curvature_ci95
        rv = self.R_vertex
        # A zig-zag crease has no circle to quote (R, curvature and their intervals null).
        arc = self.success and not self.zigzag
        d = {
            # A crease straight within its uncertainty has no finite R to quote: null, never
            # a wild number (its curvature and interval are the answer).
            f"R_{unit}": self.R * scale if arc and not self.straight else None,
            f"R_{unit}_ci95": [ci[0] * scale, ci[1] * scale] if arc else None,
            f"curvature_per_{unit}": self.curvature / scale if arc else None,
            f"curvature_per_{unit}_ci95": [cci[0] / scale, cci[1] / scale] if arc else None,
            "crease_zigzag": bool(self.zigzag),
            f"R_vertex_{unit}": None if rv is None else rv * scale,
            f"fit_rms_{unit}": f.rms * scale if self.success else None,
            "arc_angle_deg": f.arc_angle_deg if self.success else None,
            "n_vertices": int(len(self.turning_angles)),
            "turning_angles_deg": np.degrees(self.turning_angles).tolist(),
            "turning_angle_std_deg": np.degrees(self.turning_angle_std).tolist(),
            "kappa_discrete_per_mm": self.kappa_discrete,
        }
        return d

    def to_input_frame(self, uv: np.ndarray) -> np.ndarray:
        """Map plane-frame points back to the input frame ((n, 3) for 3D input)."""
        uv = np.asarray(uv, dtype=float).reshape(-1, 2)
        return uv if self.plane is None else self.plane.lift(uv)


def measure_crease(
    points: np.ndarray,
    *,
    N: int | None = None,
    w: float | None = None,
    towards: np.ndarray | None = None,
    robust: str | None = None,
    detect: bool = True,
    seed: int = 0,
    correlation_length: float | None = None,
    breaks=None,
) -> CreaseMeasurement:
    """Measure R, curvature, vertices and Eq. 1 on an ordered crease curve.

    Parameters
    ----------
    points : (n, 2) or (n, 3) float ndarray
        Densely sampled points of the crease, ordered from one end to the other,
        in any length unit (px, mm).
    N : int, optional
        Number of vertices (transverse creases).  Known: exactly N kinks are fitted.
        Unknown: the count is chosen from the data.
    w : float, optional
        Face width in mm; with N it gives ``kappa_discrete`` in 1/mm.
    towards : (2,) or (3,) float ndarray, optional
        Direction from the crease towards the sheet's free edges (in the input
        frame); it fixes the sign of the curvature and turning angles.  Default:
        towards the fitted centre (curvature >= 0).
    robust : {None, 'ransac', 'cauchy'}
        Passed to :func:`fit_circle`.
    detect : bool
        Detect vertices (set False for a smooth curve).
    seed : int
    correlation_length : float, optional
        Arc length (input units) over which the errors of neighbouring points are
        correlated: a smoothed or resampled curve holds fewer independent points than
        points.  The curvature's standard error (and so both intervals) is widened by
        sqrt(n x correlation_length / length), at least 1; the turning angles' standard errors
        likewise.  Default: independent points.
    breaks : (N+2,) or (N+1, 2) int array-like, optional
        Known straight pieces (index of each piece's first point and n at the end, or each
        piece's [start, stop)), as a simulation knows them from its vertices' rest positions:
        the vertices are then not searched (:func:`accordion.polyline.segmentation_from_breaks`).

    Returns
    -------
    CreaseMeasurement
        Falsy, with a message, when the circle fit fails.
    """
    X = np.asarray(points, dtype=float)
    if X.ndim != 2 or X.shape[1] not in (2, 3):
        raise ValueError(f"points must be (n, 2) or (n, 3), got shape {X.shape}")
    if X.shape[0] < 3:
        msg = f"too few crease points ({X.shape[0]})"
        return CreaseMeasurement(False, msg, CircleFit(False, msg))
    if not np.all(np.isfinite(X)):
        return CreaseMeasurement(False, "crease points contain NaN or inf", CircleFit(False, "non-finite"))
    warnings: list[str] = []
    plane = None
    if X.shape[1] == 3:
        try:
            plane = fit_plane(X)
        except ValueError:
            plane = None
        if plane is None:
            # Exactly straight 3D crease: any plane through it; curvature 0.
            d = X[-1] - X[0]
            d = d / np.linalg.norm(d)
            helper = np.eye(3)[np.argmin(np.abs(d))]
            n = np.cross(d, helper)
            n /= np.linalg.norm(n)
            c = X.mean(axis=0)
            plane = Plane(c, n, np.vstack([d, np.cross(n, d)]), np.zeros(3), 0.0)
        U = plane.project(X)
        t2 = None if towards is None else np.asarray(towards, float) @ plane.basis.T
        span = float(np.linalg.norm(X.max(axis=0) - X.min(axis=0)))
        if plane.rms > 0.05 * span:
            warnings.append(
                f"the crease is far from planar (rms {plane.rms:.3g} off its best plane over a span "
                f"of {span:.3g}): the projected R may mislead"
            )
    else:
        U = X
        t2 = None if towards is None else np.asarray(towards, float)
    if t2 is not None and (t2.shape != (2,) or not np.all(np.isfinite(t2)) or not np.any(t2)):
        raise ValueError("towards must be a finite non-zero direction of the points' dimension")

    fit = fit_circle(U, robust=robust, seed=seed)
    if not fit:
        return CreaseMeasurement(False, f"circle fit failed: {fit.message}", fit, plane=plane, points_2d=U)
    factor = 1.0
    if correlation_length:
        length = float(np.linalg.norm(np.diff(U, axis=0), axis=1).sum())
        if length > 0:
            factor = math.sqrt(max(1.0, len(U) * float(correlation_length) / length))
            fit = dataclasses.replace(fit, k_std=fit.k_std * factor)
    warnings.extend(fit.warnings)
    if t2 is None:
        t2 = fit.normal * (1.0 if fit.k >= 0 else -1.0)
    curv = fit.signed_curvature(t2)
    curv_ci = fit.signed_curvature_ci95(t2)
    R = fit.radius
    R_ci = fit.radius_ci95

    seg = None
    theta = np.zeros(0)
    theta_std = np.zeros(0)
    vfit = None
    if detect:
        try:
            seg = detect_vertices(U, n_vertices=N) if breaks is None else segmentation_from_breaks(U, breaks)
        except ValueError as exc:
            warnings.append(f"no vertices detected: {exc}")
        if seg is not None:
            chord = U[-1] - U[0]
            left = np.array([-chord[1], chord[0]])
            orient = 1.0 if left @ t2 >= 0 else -1.0
            theta = orient * seg.turning_angles
            # the same correlated points: the standard errors of the pieces' directions widen
            # alike (outside check, 2026-12-13: scan turning angles 7.8-10.7 deg for a true
            # 9.56 reported +-0.07-0.1 deg)
            theta_std = seg.turning_angle_std * factor
            if len(seg.vertices) >= 3:
                vfit = fit_circle(seg.vertices)
    lo_c, hi_c = curv_ci
    if _zigzag(theta, theta_std):
        warnings.append("the crease zig-zags instead of curving (turning angles "
                        + ", ".join(f"{a:+.1f}" for a in np.degrees(theta)) + " deg): no circle describes it, "
                        "R and the curvature are reported as null")
    elif lo_c <= 0 <= hi_c or fit.arc_angle_deg < STRAIGHT_ARC_DEG:
        warnings.append("the crease is straight within its uncertainty: R is unbounded (reported as null); "
                        "quote the curvature and its interval")
    elif np.isfinite(R) and np.all(np.isfinite(R_ci)):
        reach = max(R_ci[1] - R, R - R_ci[0]) / abs(R)
        if reach > WIDE_R_INTERVAL:
            warnings.append(f"R is known to {100 * reach:.1f}% only (95% interval {R_ci[0]:.4g} to {R_ci[1]:.4g}): "
                            "quote the interval")
    kappa = None
    if N is not None and w is not None and seg is not None and len(theta) == N:
        kappa = kappa_discrete(theta, N, w)
    return CreaseMeasurement(
        success=True,
        message="ok",
        fit=fit,
        curvature=curv,
        curvature_ci95=curv_ci,
        R=R,
        R_ci95=R_ci,
        vertex_fit=vfit,
        segmentation=seg,
        turning_angles=theta,
        turning_angle_std=theta_std,
        kappa_discrete=kappa,
        plane=plane,
        points_2d=U,
        towards_2d=t2,
        warnings=tuple(warnings),
    )


def _zigzag(theta, theta_std) -> bool:
    """Turning angles (radians) of which one turns against the others' sense by more than
    ``ZIGZAG_SIGMAS`` of its standard errors, more than their mean and more than rounding
    (``STRAIGHT_ARC_DEG``) (``CreaseMeasurement.zigzag``)."""
    th = np.asarray(theta, float)
    if th.size < 2:
        return False
    sd = np.asarray(theta_std, float)
    sd = sd if sd.shape == th.shape else np.zeros_like(th)
    mean = float(th.mean())
    against = -np.sign(mean) * th if mean != 0 else np.abs(th)
    # rounding-level angles (a flat sheet's exact lines: sd = 0) are no turn at all
    floor = math.radians(STRAIGHT_ARC_DEG)
    return bool(np.any((against > ZIGZAG_SIGMAS * sd) & (against > abs(mean)) & (against > floor)))


def curvature_profile(
    points: np.ndarray,
    window: float,
    *,
    n_samples: int = 60,
    towards: np.ndarray | None = None,
) -> dict:
    """Curvature along an ordered 2D curve by circle fits in a sliding window.

    Parameters
    ----------
    points : (n, 2) float ndarray
        Ordered crease points (any length unit).
    window : float
        Arc length of each window (same unit); use about 3 face widths on a
        kinked crease so that each window spans several vertices.
    n_samples : int
        Window centres, evenly spaced over the part of the curve where a whole
        window fits.
    towards : (2,) float ndarray, optional
        Sign reference (as in :func:`measure_crease`).

    Returns
    -------
    dict
        ``s`` (n_samples,) window centres in arc length, ``curvature`` (signed,
        1/unit), ``curvature_ci95`` (n_samples, 2) and ``window``.
    """
    from .polyline import arc_length

    P = np.asarray(points, dtype=float)
    s = arc_length(P)
    L = s[-1]
    if window >= L or window <= 0:
        return {"s": [], "curvature": [], "curvature_ci95": [], "window": window}
    centres = np.linspace(window / 2, L - window / 2, n_samples)
    if towards is None:
        f = fit_circle(P, ci="covariance")
        towards = f.normal * (1.0 if f.k >= 0 else -1.0)
    ks, cis = [], []
    for c in centres:
        sel = np.abs(s - c) <= window / 2
        f = fit_circle(P[sel], ci="covariance")
        if not f:
            ks.append(math.nan)
            cis.append((math.nan, math.nan))
            continue
        ks.append(f.signed_curvature(towards))
        cis.append(f.signed_curvature_ci95(towards))
    return {"s": centres, "curvature": np.array(ks), "curvature_ci95": np.array(cis), "window": window}
