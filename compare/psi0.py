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

    brackets = []
    for a, b, fa, fb in zip(grid[:-1], grid[1:], vals[:-1], vals[1:], strict=True):
        if math.isfinite(fa) and math.isfinite(fb) and ((fa - curvature_exp) * (fb - curvature_exp) < 0
                                                         or fa == curvature_exp):
            brackets.append((a, b))
    if len(brackets) > 1:
        # R_sim(Psi0) is not monotonic over the range (the simulator's equilibria jump):
        # several rest angles give the measured curvature and none is the answer
        where = ", ".join(f"[{a:g}, {b:g}]" for a, b in brackets)
        return Psi0Fit(False, f"several rest angles give the measured curvature {curvature_exp:.4g}/mm (in {where} "
                       "deg): the simulated curvature is not monotonic in Psi0 (different equilibria); "
                       "narrow --psi0-range around one", evaluations=evals)
    p = None
    if brackets:
        a, b = brackets[0]
        p = a if f(a) == curvature_exp else brentq(lambda q: f(q) - curvature_exp, a, b, xtol=xtol_deg)
        # on the grid only: Brent's own evaluations may straddle a small jump at the root
        # itself (N=5 l=30 w=14.3 near 120 deg: +2.3% within 0.1 deg), which moves the
        # answer by no more than its tolerance; a reversal between grid points next to the
        # bracket can hide another root
        jump = _jump_near(dict(zip(grid, vals, strict=True)), a, b, MONOTONE_RTOL)
        if jump is not None:
            (qa, va), (qb, vb) = jump
            return Psi0Fit(False, f"the simulated curvature steps from {va:.4g} to {vb:.4g}/mm between Psi0 = "
                           f"{qa:g} and {qb:g} deg, against its trend and next to the solution (different "
                           "equilibria): another rest angle may match the measured curvature; narrow "
                           "--psi0-range or refine it", evaluations=evals)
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


#: A step of the simulated curvature against the trend of the range by more than this
#: fraction of its size is a jump between equilibria, not the smooth R(Psi0).
MONOTONE_RTOL = 0.02


def _jump_near(cache: dict, a: float, b: float, rtol: float):
    """The first pair of neighbouring evaluations (``cache``: Psi0 -> curvature) within one
    grid interval of the bracket [a, b] whose curvature steps against the overall trend by
    more than ``rtol`` (relative), or None.  Outside check (2026-12-13): the N=7 l=80 w=14.3 simulation at Psi0 = 92 deg
    gave R = 37 mm between ~62 mm neighbours, and the root was taken at that jump (94.2 deg,
    interval 0.03 deg wide) instead of near 90."""
    pts = sorted((q, v) for q, v in cache.items() if math.isfinite(v))
    if len(pts) < 3:
        return None
    trend = math.copysign(1.0, pts[-1][1] - pts[0][1])
    width = b - a
    for (qa, va), (qb, vb) in zip(pts[:-1], pts[1:], strict=True):
        if qb < a - width - 1e-9 or qa > b + width + 1e-9:
            continue
        if (vb - va) * trend < -rtol * max(abs(va), abs(vb)):
            return (qa, va), (qb, vb)
    return None
