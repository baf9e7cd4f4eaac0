"""Effective rest angle: the Psi0 whose simulated R equals the measured one.

R_sim(Psi0) rises with Psi0 (the paper's supplementary "effect of the rest angle",
R -> inf as Psi0 -> 180 deg), so the root of R_sim(Psi0) = R_exp is bracketed on a
coarse grid and refined by Brent's method; curvature 1/R is used instead of R so
that the function stays finite near a flat sheet.  The interval of the measured
curvature maps to an interval of Psi0 through the local slope dk/dPsi0 at the root.

References
----------
Brent, R. P. (1973). Algorithms for Minimization without Derivatives, ch. 4.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

from scipy.optimize import brentq

__all__ = ["Psi0Fit", "fit_psi0"]


@dataclass(frozen=True)
class Psi0Fit:
    """Result of :func:`fit_psi0`.

    Attributes
    ----------
    success : bool
    message : str
    psi0_deg : float
    psi0_ci95_deg : (lo, hi); an end is None when the interval runs off the range
    evaluations : list of (psi0_deg, curvature_per_mm)
        Every simulation made (or record reused), in order.
    """

    success: bool
    message: str
    psi0_deg: float = math.nan
    psi0_ci95_deg: tuple = (None, None)
    evaluations: list = field(default_factory=list)

    def __bool__(self) -> bool:
        return bool(self.success)


def fit_psi0(
    curvature_sim: Callable[[float], float],
    curvature_exp: float,
    curvature_exp_ci95: tuple[float, float] | None = None,
    *,
    lo_deg: float = 60.0,
    hi_deg: float = 175.0,
    n_grid: int = 6,
    xtol_deg: float = 0.1,
    known: dict[float, float] | None = None,
) -> Psi0Fit:
    """Solve curvature_sim(Psi0) = curvature_exp for Psi0.

    Parameters
    ----------
    curvature_sim : callable
        Psi0 in degrees -> simulated signed curvature 1/R (1/mm); NaN when the
        simulation failed.  Calls are cached.
    curvature_exp : float
        Measured signed curvature, 1/mm.
    curvature_exp_ci95 : (lo, hi), optional
        Its 95% interval.
    lo_deg, hi_deg : float
        Search range.
    n_grid : int
        Points of the bracketing grid.
    xtol_deg : float
        Brent tolerance.
    known : dict, optional
        Psi0 (deg) -> curvature already simulated (sweep records): they are used
        without calling ``curvature_sim``; when ``n_grid`` or more of them lie in
        the range and span most of it, they replace the bracketing grid.

    Returns
    -------
    Psi0Fit
        Falsy when the measured curvature is outside the simulated range.
    """
    cache: dict[float, float] = {}
    evals: list = []

    def f(psi):
        psi = round(float(psi), 6)
        if psi not in cache:
            cache[psi] = float(curvature_sim(psi))
            evals.append((psi, cache[psi]))
        return cache[psi]

    inside = {round(float(q), 6): float(v) for q, v in (known or {}).items() if lo_deg <= q <= hi_deg}
    cache.update(inside)
    grid = [lo_deg + (hi_deg - lo_deg) * i / (n_grid - 1) for i in range(n_grid)]
    if len(inside) >= n_grid and max(inside) - min(inside) >= 0.8 * (hi_deg - lo_deg):
        grid = sorted(inside)
    for q in sorted(inside):
        evals.append((q, inside[q]))
    vals = [f(p) for p in grid]

    def root(target):
        for a, b, fa, fb in zip(grid[:-1], grid[1:], vals[:-1], vals[1:], strict=True):
            if not (math.isfinite(fa) and math.isfinite(fb)):
                continue
            ga, gb = fa - target, fb - target
            if ga == 0:
                return a
            if ga * gb < 0:
                return brentq(lambda p: f(p) - target, a, b, xtol=xtol_deg)
        return None

    p = root(curvature_exp)
    if p is None:
        finite = [v for v in vals if math.isfinite(v)]
        rng = (min(finite), max(finite)) if finite else (math.nan, math.nan)
        return Psi0Fit(False, f"the measured curvature {curvature_exp:.4g}/mm is outside the simulated range "
                       f"[{rng[0]:.4g}, {rng[1]:.4g}]/mm for Psi0 in [{lo_deg:g}, {hi_deg:g}] deg",
                       evaluations=evals)
    ci = (None, None)
    if curvature_exp_ci95 is not None:
        # Propagate the interval through the local slope dk/dPsi0 at the root (from the
        # two evaluations nearest it, one on each side when possible): consistent with
        # the root whatever Brent's tolerance, and no further simulations.
        pts = sorted((q, v) for q, v in cache.items() if math.isfinite(v))
        left = [x for x in pts if x[0] < p - 1e-9]
        right = [x for x in pts if x[0] > p + 1e-9]
        if left and right:
            (qa, va), (qb, vb) = left[-1], right[0]
        else:
            near = sorted(pts, key=lambda x: abs(x[0] - p))[:2]
            (qa, va), (qb, vb) = sorted(near)
        slope = (vb - va) / (qb - qa) if qb != qa else 0.0
        if slope != 0 and all(c is not None and math.isfinite(c) for c in curvature_exp_ci95):
            ends = sorted(p + (c - curvature_exp) / slope for c in curvature_exp_ci95)
            ci = tuple(e if lo_deg <= e <= hi_deg else None for e in ends)
    return Psi0Fit(True, "ok", p, ci, evals)
