"""Circle fits to 2D points: algebraic initialisers, a geometric fit, robust options.

Why this design (measured in ``shared/research/photo-and-circle-fits.md`` and in
``benchmarks/circle_fit.py``):

* Kasa's fit (and scikit-image's ``CircleModel``, which is Kasa) is biased towards
  small circles on short arcs; Taubin, Pratt and Hyper are nearly unbiased, Hyper
  being the least biased, so Hyper is the initialiser.
* The final answer is the geometric (orthogonal-distance) least-squares circle, the
  paper's "best fitting arc", refined by Levenberg-Marquardt.
* The geometric fit is parametrised by curvature, after Chernov & Lesort (2005):
  ``P(x) = A |x|^2 + B x + C y + D = 0`` with ``B^2 + C^2 - 4 A D = 1``, whose
  orthogonal distance is ``d = 2 P / (1 + sqrt(1 + 4 A P))``.  A straight line is
  the regular point ``A = 0``, so a nearly straight crease gives a small, stable
  curvature ``2 A`` with a wide interval instead of a wild radius.
* With outliers a least-median-of-squares (RANSAC-family) search on 3-point circles
  picks the inliers, which are then refitted geometrically (a RANSAC that refits
  with Kasa inherits Kasa's bias).

References
----------
Al-Sharadqah, A. & Chernov, N. (2009). Error analysis for circle fitting
algorithms. Electron. J. Statist. 3, 886-911. doi:10.1214/09-EJS419
Chernov, N. & Lesort, C. (2005). Least squares fitting of circles. J. Math. Imaging
Vis. 23, 239-252. doi:10.1007/s10851-005-0482-8
Taubin, G. (1991). Estimation of planar curves, surfaces and nonplanar space curves
defined by implicit equations. IEEE TPAMI 13, 1115-1138. doi:10.1109/34.103273
Rousseeuw, P. J. (1984). Least median of squares regression. JASA 79, 871-880.
doi:10.1080/01621459.1984.10477105
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import linalg, optimize

__all__ = ["CircleFit", "fit_circle", "ALGEBRAIC_METHODS"]

#: z-value of a two-sided 95% normal interval.
Z95 = 1.959963984540054
#: Below this subtended angle (degrees) conventional fits are unstable; we warn.
SHORT_ARC_DEG = 20.0
ALGEBRAIC_METHODS = ("kasa", "pratt", "taubin", "hyper")
#: Relative curvature uncertainty above which ci='auto' bootstraps.
BOOTSTRAP_REL_SD = 0.1


@dataclass(frozen=True)
class CircleFit:
    """Result of :func:`fit_circle`.  Falsy when the fit failed.

    The circle is stored by curvature so that the straight-line limit is regular:
    its point ``mid`` nearest the middle of the data, the unit ``normal`` there and
    the signed curvature ``k``; the centre is ``mid + normal / k``.

    Attributes
    ----------
    success : bool
    message : str
        Why the fit failed, or 'ok'.
    method : str
        'geometric' or the algebraic method's name, plus the robust option.
    mid : (2,) float ndarray
        Point of the circle nearest the middle of the data (input units).
    normal : (2,) float ndarray
        Unit normal of the circle at ``mid``.
    k : float
        Curvature signed so that the centre lies at ``mid + normal / k``
        (1/input units); 0 for a straight line.
    k_std : float
        Standard deviation of ``k`` from the fit's covariance
        ``sigma^2 (J^T J)^-1`` (nan for algebraic fits).
    rms : float
        Root-mean-square orthogonal distance of the inliers to the circle.
    arc_angle_deg : float
        Angle the inliers subtend at the centre, degrees (0-360).
    n_points : int
        Number of points used (inliers).
    inliers : (n,) bool ndarray
        Which input points were used.
    warnings : tuple of str
    """

    success: bool
    message: str
    method: str = ""
    mid: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    normal: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    k: float = math.nan
    k_std: float = math.nan
    rms: float = math.nan
    arc_angle_deg: float = math.nan
    n_points: int = 0
    inliers: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    warnings: tuple = ()
    k_ci95: tuple | None = None
    ci_method: str = "covariance"

    def __bool__(self) -> bool:
        return bool(self.success)

    # ------------------------------------------------------------------ derived
    @property
    def curvature(self) -> float:
        """Unsigned curvature 1/R (1/input units)."""
        return abs(self.k)

    @property
    def radius(self) -> float:
        """Radius R = 1/|k| (input units); inf for a straight line."""
        return math.inf if self.k == 0 else 1.0 / abs(self.k)

    @property
    def center(self) -> np.ndarray:
        """Centre of the circle, (2,) float ndarray; inf for a straight line."""
        if self.k == 0:
            return np.full(2, np.inf)
        return self.mid + self.normal / self.k

    @property
    def curvature_ci95(self) -> tuple[float, float]:
        """95% interval of the unsigned-curvature estimate |k| +- 1.96 k_std.

        The lower end may be negative: the data do not rule out the opposite bending
        direction (a nearly straight crease).
        """
        lo, hi = self._k_interval()
        return (lo, hi) if self.k >= 0 else (-hi, -lo)

    def _k_interval(self) -> tuple[float, float]:
        if self.k_ci95 is not None:
            return self.k_ci95
        return (self.k - Z95 * self.k_std, self.k + Z95 * self.k_std)

    @property
    def radius_ci95(self) -> tuple[float, float]:
        """95% interval of R from :attr:`curvature_ci95`; the upper end is inf when
        the curvature interval reaches zero (a straight line is not excluded)."""
        lo_k, hi_k = self.curvature_ci95
        lo = 1.0 / hi_k if hi_k > 0 else math.inf
        hi = 1.0 / lo_k if lo_k > 0 else math.inf
        return (lo, hi)

    def signed_curvature(self, towards: np.ndarray) -> float:
        """Curvature, positive when the centre lies on the side of ``towards``.

        Parameters
        ----------
        towards : (2,) array_like
            A direction; for a crease, the direction from the crease towards the
            sheet's free edges, so that an arch standing on its edges is positive
            (``shared/CONVENTIONS.md``).
        """
        d = float(np.dot(self.normal, np.asarray(towards, dtype=float)))
        return self.k if d >= 0 else -self.k

    def signed_curvature_ci95(self, towards: np.ndarray) -> tuple[float, float]:
        """95% interval of :meth:`signed_curvature`: ``k +- 1.96 k_std`` with the same
        sign convention.  This (not :attr:`curvature_ci95`) is the interval to quote
        when the sign may be in doubt: it is not folded at zero."""
        lo, hi = self._k_interval()
        return (lo, hi) if self.signed_curvature(towards) == self.k else (-hi, -lo)

    def residuals(self, points: np.ndarray) -> np.ndarray:
        """Signed orthogonal distances of points to the circle, (n,) float ndarray.

        Positive outside the circle (``|x - centre| - R``); for a straight line,
        positive on the side opposite to ``normal``.
        """
        # P(x) = A |x - mid|^2 - normal . (x - mid) is Pratt-normalised, with A = k/2.
        A = self.k / 2.0
        X = np.asarray(points, dtype=float) - self.mid
        P = A * np.einsum("ij,ij->i", X, X) - X @ self.normal
        d = _geometric_distance(A, P)
        return -d if A < 0 else d


def fit_circle(
    points: np.ndarray,
    method: str = "geometric",
    robust: str | None = None,
    *,
    residual_threshold: float | None = None,
    n_trials: int = 500,
    seed: int = 0,
    ci: str = "auto",
    n_boot: int = 300,
) -> CircleFit:
    """Fit a circle to 2D points.

    Parameters
    ----------
    points : (n, 2) array_like
        Point coordinates (any unit; results are in the same unit).  Order is
        irrelevant.
    method : {'geometric', 'hyper', 'taubin', 'pratt', 'kasa'}
        'geometric' (default) is the orthogonal-distance least-squares circle by
        Levenberg-Marquardt from a Hyper start; the others return the algebraic fit
        alone (for comparison; Kasa is biased on short arcs).
    robust : {None, 'ransac', 'cauchy'}
        None: all points count.  'ransac': least-median-of-squares search over
        3-point circles, inliers within 2.5 robust sigmas (or ``residual_threshold``),
        then a geometric refit of the inliers, repeated until the inlier set is
        stable.  'cauchy': geometric fit with a Cauchy loss (an M-estimator; reliable
        from about 45 degrees of arc).
    residual_threshold : float, optional
        Inlier distance for 'ransac', in input units; default from the data.
    n_trials : int
        Random 3-point samples for 'ransac'.
    seed : int
        Seed of the random generators ('ransac', bootstrap).
    ci : {'auto', 'covariance', 'bootstrap'}
        How the 95% interval of the curvature is found.  'covariance':
        ``k +- 1.96 sqrt(sigma^2 (J^T J)^-1)``, exact to first order in the noise.
        'bootstrap': residual bootstrap (``n_boot`` refits of the fitted circle plus
        resampled residuals), basic-interval quantiles; it captures the heavy tails
        of the curvature when the noise is comparable to the arc's sagitta.
        'auto' (default): covariance, switching to the bootstrap when the relative
        uncertainty ``k_std / |k|`` exceeds 0.1 (measured: there the first-order
        interval under-covers, 70% instead of 95% at 10 deg of arc and noise 2% of R).

    Returns
    -------
    CircleFit
        Falsy with a message when the fit is impossible (fewer than 3 distinct
        points, non-finite input, or no convergence).

    Notes
    -----
    The coordinates are centred and scaled to unit RMS radius before fitting; the
    geometric fit is then run in a frame whose origin lies on the initial circle
    near the data, where the Chernov-Lesort parameters (A, D, theta) are well
    conditioned for any arc from a straight segment to a full circle.
    """
    P = np.asarray(points, dtype=float)
    if P.ndim != 2 or P.shape[1] != 2:
        raise ValueError(f"points must be (n, 2), got shape {P.shape}")
    if method not in ("geometric", *ALGEBRAIC_METHODS):
        raise ValueError(f"method must be 'geometric' or one of {ALGEBRAIC_METHODS}, got {method!r}")
    if robust not in (None, "ransac", "cauchy"):
        raise ValueError(f"robust must be None, 'ransac' or 'cauchy', got {robust!r}")
    n = P.shape[0]
    if n < 3:
        return CircleFit(False, f"a circle needs at least 3 points, got {n}")
    if not np.all(np.isfinite(P)):
        return CircleFit(False, "points contain NaN or inf")

    m = P.mean(axis=0)
    s = math.sqrt(np.mean(np.sum((P - m) ** 2, axis=1)))
    if not s > 0:
        return CircleFit(False, "all points coincide")
    U = (P - m) / s
    if np.linalg.matrix_rank(U - U.mean(axis=0), tol=1e-12) < 1:
        return CircleFit(False, "all points coincide")

    label = method if robust is None else f"{method}+{robust}"
    if robust == "ransac":
        thr = None if residual_threshold is None else residual_threshold / s
        inl = _lmeds_inliers(U, n_trials, seed, thr)
        if inl.sum() < 3:
            return CircleFit(False, "RANSAC found fewer than 3 inliers", label)
        for _ in range(10):
            fit = _fit_normalised(U[inl], method, loss="linear")
            if fit is None:
                return CircleFit(False, "geometric refit of the inliers failed", label)
            r = np.abs(_distances(fit, U))
            if thr is not None:
                cut = thr
            else:
                sig = max(_rms(r[inl]), 1e-12)
                cut = 3.0 * sig
            new = r <= cut
            if new.sum() < 3 or np.array_equal(new, inl):
                break
            inl = new
    else:
        inl = np.ones(n, bool)
        fit = _fit_normalised(U, method, loss="cauchy" if robust == "cauchy" else "linear")
        if fit is None:
            return CircleFit(False, "the fit did not converge", label)

    A, g, D, cov_A = fit  # in the normalised frame
    if not np.isfinite(A) or not np.all(np.isfinite(g)):
        return CircleFit(False, "the fit did not converge (non-finite parameters)", label)
    q = float(np.hypot(*g))
    # Point of the circle nearest the frame origin, and the outward normal there.
    d0 = _geometric_distance(A, np.array([D]))[0]
    mid_u = -d0 * g / q
    normal = -g / q
    k_u = 2.0 * A
    Uin = U[inl]
    dist = _distances((A, g, D, cov_A), Uin)
    rms_u = _rms(dist)
    if method == "geometric" and Uin.shape[0] > 3:
        k_std_u = 2.0 * math.sqrt(max(cov_A, 0.0))
    else:
        k_std_u = math.nan
    k_ci_u = None
    ci_used = "covariance"
    if method == "geometric" and robust is None and Uin.shape[0] > 3:
        boot = ci == "bootstrap" or (
            ci == "auto" and np.isfinite(k_std_u) and k_std_u > BOOTSTRAP_REL_SD * abs(k_u)
        )
        if boot:
            k_ci_u = _bootstrap_k(Uin, mid_u, normal, k_u, dist, n_boot, seed)
            ci_used = "bootstrap"
    arc = _arc_angle(Uin, mid_u, normal, k_u)
    warn = []
    if arc < SHORT_ARC_DEG:
        warn.append(
            f"short arc ({arc:.1f} deg < {SHORT_ARC_DEG:.0f} deg): R is poorly constrained; "
            "rely on the curvature and its interval"
        )
    if robust is not None and inl.sum() < n:
        warn.append(f"{n - int(inl.sum())} of {n} points rejected as outliers")
    return CircleFit(
        success=True,
        message="ok",
        method=label,
        mid=m + s * mid_u,
        normal=normal,
        k=k_u / s,
        k_std=k_std_u / s,
        rms=s * rms_u,
        arc_angle_deg=arc,
        n_points=int(inl.sum()),
        inliers=inl,
        warnings=tuple(warn),
        k_ci95=None if k_ci_u is None else (k_ci_u[0] / s, k_ci_u[1] / s),
        ci_method=ci_used,
    )


# ---------------------------------------------------------------------- internals
def _rms(r: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(r)))) if r.size else math.nan


def _geometric_distance(A: float, P: np.ndarray) -> np.ndarray:
    """Orthogonal distance for a Pratt-normalised implicit circle (Chernov-Lesort)."""
    return 2.0 * P / (1.0 + np.sqrt(np.maximum(1.0 + 4.0 * A * P, 0.0)))


def _distances(fit, U: np.ndarray) -> np.ndarray:
    A, g, D, _ = fit
    P = A * np.einsum("ij,ij->i", U, U) + U @ g + D
    return _geometric_distance(A, P)


def _algebraic(U: np.ndarray, method: str) -> np.ndarray | None:
    """Algebraic fit (A, B, C, D), Pratt-normalised (B^2 + C^2 - 4AD = 1)."""
    x, y = U[:, 0], U[:, 1]
    z = x * x + y * y
    Z = np.column_stack([z, x, y, np.ones_like(x)])
    if method == "kasa":
        sol, *_ = np.linalg.lstsq(Z[:, 1:], -z, rcond=None)
        a = np.array([1.0, *sol])
    else:
        M = Z.T @ Z / len(x)
        zb, xb, yb = z.mean(), x.mean(), y.mean()
        if method == "hyper":
            Hm = np.array([[8 * zb, 4 * xb, 4 * yb, 2], [4 * xb, 1, 0, 0], [4 * yb, 0, 1, 0], [2, 0, 0, 0]])
        elif method == "taubin":
            Hm = np.array([[4 * zb, 2 * xb, 2 * yb, 0], [2 * xb, 1, 0, 0], [2 * yb, 0, 1, 0], [0, 0, 0, 0]])
        else:  # pratt
            Hm = np.array([[0, 0, 0, -2], [0, 1, 0, 0], [0, 0, 1, 0], [-2, 0, 0, 0]], float)
        # Generalised eigenproblem M a = eta H a: the fit is the eigenvector of the
        # smallest non-negative eta.  Solved as H a = (1/eta) M a to keep M (PSD)
        # on the right where H is singular (Taubin); regularise M when exactly singular.
        try:
            w, V = linalg.eig(Hm, M + 1e-14 * np.trace(M) * np.eye(4))
        except (linalg.LinAlgError, ValueError):
            return None
        w = np.real(w)
        ok = np.isfinite(w) & (w > 0)
        if not ok.any():
            return None
        # eta = 1 / w, smallest non-negative eta <=> largest positive w
        i = np.flatnonzero(ok)[np.argmax(w[ok])]
        a = np.real(V[:, i])
    A, B, C, D = a
    norm2 = B * B + C * C - 4 * A * D
    if not norm2 > 0:
        return None
    return a / math.sqrt(norm2)


def _fit_normalised(U: np.ndarray, method: str, loss: str):
    """Return (A, g=(B, C), D, var(A)) in the frame of U, or None."""
    init = "hyper" if method == "geometric" else method
    a = _algebraic(U, init)
    if a is None:
        a = _algebraic(U, "kasa")
        if a is None:
            return None
    A, B, C, D = a
    if method != "geometric":
        return A, np.array([B, C]), D, math.nan
    # Frame origin o on the initial circle, nearest the data centroid.
    g = np.array([B, C])
    q = np.hypot(B, C)
    if q > 1e-9:
        o = -_geometric_distance(A, np.array([D]))[0] * g / q
    else:  # circle centred on the centroid: any point of it will do
        o = np.array([1.0 / (2.0 * abs(A)), 0.0])
    V = U - U.mean(axis=0) * 0.0 - o
    B1, C1 = 2 * A * o + g
    D1 = A * o @ o + g @ o + D
    theta0 = math.atan2(C1, B1)
    zz = np.einsum("ij,ij->i", V, V)
    x, y = V[:, 0], V[:, 1]

    def unpack(p):
        A_, D_, th = p
        q_ = math.sqrt(max(1.0 + 4.0 * A_ * D_, 1e-300))
        return A_, D_, th, q_

    def fun(p):
        return _cl_residual_jac(p[0], p[1], p[2], x, y, zz)[0]

    def jac(p):
        return _cl_residual_jac(p[0], p[1], p[2], x, y, zz)[1]

    p0 = np.array([A, D1, theta0])
    try:
        if loss == "linear" and U.shape[0] >= 3:
            res = optimize.least_squares(
                fun, p0, jac=jac, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=2000
            )
        else:
            r0 = np.abs(fun(p0))
            f_scale = max(1.4826 * float(np.median(r0)), 1e-9)
            res = optimize.least_squares(
                fun, p0, jac=jac, method="trf", loss=loss, f_scale=f_scale,
                xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=2000,
            )
    except (ValueError, np.linalg.LinAlgError):
        return None
    if not np.all(np.isfinite(res.x)) or res.status <= 0:
        return None
    A_, D_, th, q_ = unpack(res.x)
    J = jac(res.x)
    r = fun(res.x)
    dof = max(len(r) - 3, 1)
    sigma2 = float(r @ r) / dof
    try:
        cov = sigma2 * np.linalg.pinv(J.T @ J)
        var_A = float(cov[0, 0])
    except np.linalg.LinAlgError:
        var_A = math.nan
    # Back to the frame of U: P_U(u) = P_V(u - o).
    gV = q_ * np.array([math.cos(th), math.sin(th)])
    gU = gV - 2 * A_ * o
    DU = A_ * o @ o - gV @ o + D_
    return A_, gU, DU, var_A


def _cl_residual_jac(A, D, th, x, y, zz):
    """Chernov-Lesort distances and their Jacobian w.r.t. (A, D, theta).

    A, D, th broadcast against x, y, zz (e.g. (B, 1) against (B, n)).
    Returns d (..., n) and J (..., n, 3).
    """
    q = np.sqrt(np.maximum(1.0 + 4.0 * A * D, 1e-300))
    c, s_ = np.cos(th), np.sin(th)
    u = c * x + s_ * y
    P = A * zz + q * u + D
    r = np.sqrt(np.maximum(1.0 + 4.0 * A * P, 1e-300))
    den = 1.0 + r
    d = 2.0 * P / den
    dd_dP = 2.0 / den - 2.0 * P / den**2 * (2.0 * A / r)
    dd_dA_explicit = -2.0 * P / den**2 * (2.0 * P / r)
    dP_dA = zz + u * 2.0 * D / q
    dP_dD = 1.0 + u * 2.0 * A / q
    dP_dth = q * (-s_ * x + c * y)
    J = np.stack([dd_dP * dP_dA + dd_dA_explicit, dd_dP * dP_dD, dd_dP * dP_dth], axis=-1)
    return d, J


def _bootstrap_k(U, mid, normal, k, dist, n_boot, seed, iters=12):
    """Basic residual-bootstrap 95% interval of the curvature k (normalised frame).

    Each replicate moves the points' feet on the fitted circle by residuals drawn
    with replacement, along the circle's normal, and is refitted by Gauss-Newton from
    the fitted circle; all replicates are solved at once (batched 3x3 systems).
    """
    rng = np.random.default_rng(seed)
    A0 = k / 2.0
    X = U - mid  # frame with the origin on the fitted circle: D = 0
    grad = 2 * A0 * X - normal  # grad P for P(x) = A|x|^2 - normal.x
    gn = grad / np.linalg.norm(grad, axis=1, keepdims=True)
    foot = X - dist[:, None] * gn
    # Residuals inflated by sqrt(n / (n - 3)): the fit absorbed 3 degrees of freedom.
    infl = math.sqrt(dist.size / max(dist.size - 3, 1))
    R = infl * rng.choice(dist, size=(n_boot, dist.size), replace=True)
    V = foot[None] + R[..., None] * gn[None]
    x, y = V[..., 0], V[..., 1]
    zz = x * x + y * y
    th0 = math.atan2(-normal[1], -normal[0])
    p = np.tile([A0, 0.0, th0], (n_boot, 1))
    # A replicate whose Gauss-Newton diverges goes non-finite and is dropped below (``ok``);
    # the floating-point warnings it raises on the way are not the user's concern.
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        for _ in range(iters):
            d, J = _cl_residual_jac(p[:, :1], p[:, 1:2], p[:, 2:3], x, y, zz)
            JtJ = np.einsum("bni,bnj->bij", J, J)
            Jtr = np.einsum("bni,bn->bi", J, d)
            try:
                step = np.linalg.solve(JtJ + 1e-14 * np.eye(3), Jtr[..., None])[..., 0]
            except np.linalg.LinAlgError:
                return None
            p = p - step
    ok = np.all(np.isfinite(p), axis=1)
    if ok.sum() < 20:
        return None
    # Orient each replicate like the original: its normal at the origin is -(cos th, sin th).
    sign = np.where(-(np.cos(p[:, 2]) * normal[0] + np.sin(p[:, 2]) * normal[1]) >= 0, 1.0, -1.0)
    ks = (2 * p[:, 0] * sign)[ok]
    q_lo, q_hi = np.quantile(ks, [0.025, 0.975])
    return (2 * k - q_hi, 2 * k - q_lo)


def _arc_angle(U: np.ndarray, mid: np.ndarray, normal: np.ndarray, k: float) -> float:
    """Angle (degrees) subtended at the centre by points near a circle."""
    t = np.array([-normal[1], normal[0]])
    X = U - mid
    s = X @ t
    h = X @ normal
    phi = np.arctan2(k * s, 1.0 - k * h)
    phi = np.sort(phi)
    if phi.size < 2:
        return 0.0
    gaps = np.diff(phi)
    wrap = 2 * math.pi - (phi[-1] - phi[0])
    largest = max(float(gaps.max(initial=0.0)), wrap)
    return math.degrees(2 * math.pi - largest)


def _circle3(U3: np.ndarray):
    """Pratt-normalised (A, g, D) of the circle (or line) through 3 points."""
    a = _algebraic_exact3(U3)
    if a is None:
        return None
    A, B, C, D = a
    return A, np.array([B, C]), D, math.nan


def _algebraic_exact3(U3: np.ndarray):
    x, y = U3[:, 0], U3[:, 1]
    Z = np.column_stack([x * x + y * y, x, y, np.ones(3)])
    # Null vector of the 3x4 system
    _, sv, Vt = np.linalg.svd(Z)
    if sv[-1] < 1e-12 * sv[0]:
        return None  # repeated points
    a = Vt[-1]
    A, B, C, D = a
    norm2 = B * B + C * C - 4 * A * D
    if not norm2 > 0:
        return None
    return a / math.sqrt(norm2)


def _lmeds_inliers(U: np.ndarray, n_trials: int, seed: int, thr: float | None) -> np.ndarray:
    """Least-median-of-squares search over random 3-point circles."""
    rng = np.random.default_rng(seed)
    n = U.shape[0]
    best_med, best = math.inf, None
    zz = np.einsum("ij,ij->i", U, U)
    for _ in range(n_trials):
        idx = rng.choice(n, 3, replace=False)
        c = _circle3(U[idx])
        if c is None:
            continue
        A, g, D, _ = c
        r = _geometric_distance(A, A * zz + U @ g + D)
        med = float(np.median(r * r))
        if med < best_med:
            best_med, best = med, c
    if best is None:
        return np.ones(n, bool)
    r = np.abs(_distances(best, U))
    if thr is None:
        sigma = 1.4826 * (1.0 + 5.0 / max(n - 3, 1)) * math.sqrt(best_med)
        thr = max(2.5 * sigma, 1e-12)
    return r <= thr
