"""Inverse design: pattern dimensions whose simulated R hits a target.

The sweep records (a surrogate: R against l at the requested N, w, t, Psi0,
resolution) bracket the target; Brent's method on direct simulations refines the
face length l; a final simulation reports the proposal's R.  R(l) need not be
monotone (the paper's Fig. 3): every bracket is a candidate and the one whose root
lies closest to the surrogate's estimate wins; an optional required regime filters
the candidates.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

__all__ = ["DesignResult", "design_length"]

log = logging.getLogger("creaselab.design")


@dataclass(frozen=True)
class DesignResult:
    """Result of :func:`design_length` (falsy when the target is not reachable)."""

    success: bool
    message: str
    params: dict | None = None
    R_mm: float | None = None
    regime: str | None = None
    evaluations: list = field(default_factory=list)

    def __bool__(self) -> bool:
        return bool(self.success)


def design_length(
    evaluate,
    target_R: float,
    l_grid: np.ndarray,
    *,
    known: dict[float, tuple[float, str | None]] | None = None,
    regime: str | None = None,
    rtol: float = 0.01,
) -> DesignResult:
    """Find a face length l with R_sim(l) = target_R.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(l_mm) -> (R_mm or nan, regime or None)``; each call is a simulation.
    target_R : float, mm
    l_grid : (k,) float ndarray, mm
        Lengths of the bracketing scan (sweep records are reused for these when
        ``known`` has them).
    known : dict, optional
        ``{l_mm: (R_mm, regime)}`` from sweep records.
    regime : {'I', 'II', 'III'}, optional
        Required regime of the proposal.
    rtol : float
        Brent tolerance on l, relative.

    Returns
    -------
    DesignResult
    """
    cache = dict(known or {})
    evals = []

    def f(l):
        l = float(l)
        if l not in cache:
            cache[l] = evaluate(l)
            evals.append((l, *cache[l]))
        return cache[l]

    grid = sorted(float(v) for v in l_grid)
    vals = [f(l) for l in grid]
    # surrogate estimate: log-log interpolation of the nearest crossing
    cands = []
    for i in range(len(grid) - 1):
        a, b, ra, rb = grid[i], grid[i + 1], vals[i][0], vals[i + 1][0]
        if not (math.isfinite(ra) and math.isfinite(rb)):
            continue
        if (ra - target_R) * (rb - target_R) <= 0 and ra != rb:
            t = (math.log(target_R) - math.log(ra)) / (math.log(rb) - math.log(ra))
            est = math.exp(math.log(a) + t * (math.log(b) - math.log(a)))
            cands.append((a, b, est))
    if not cands:
        finite = [r for r, _ in vals if math.isfinite(r)]
        span = f"[{min(finite):.4g}, {max(finite):.4g}] mm" if finite else "nothing (no run converged)"
        return DesignResult(False, f"target R = {target_R:g} mm is not reachable on l in [{grid[0]:g}, "
                            f"{grid[-1]:g}] mm: the simulations span {span}", evaluations=evals)
    results = []
    for a, b, est in cands:
        try:
            l = brentq(lambda x: f(x)[0] - target_R, a, b, rtol=rtol, xtol=1e-3 * a)
        except (ValueError, RuntimeError):
            continue
        R, reg = f(l)
        results.append((abs(math.log(l / est)), l, R, reg))
    if regime is not None:
        results = [r for r in results if r[3] == regime]
        if not results:
            return DesignResult(False, f"no length with R = {target_R:g} mm is in regime {regime}",
                                evaluations=evals)
    if not results:
        return DesignResult(False, "root finding failed on every bracket", evaluations=evals)
    _, l, R, reg = min(results)
    return DesignResult(True, "ok", {"l_mm": l}, R, reg, evals)
