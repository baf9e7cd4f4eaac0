"""The folding protocol of the paper's Supplementary ("Folding simulation").

"We start by heating the central crease until the gradient reaches 0.2 dT. Then, we heat
the transverse creases until the gradient also reaches 0.2 dT. Finally, we repeat the
operation by 0.2 dT increment until all the creases reach a gradient of dT."  The thermal
gradient sets the crease's rest curvature, i.e. its rest fold angle, linearly (their
Eq. S2), so a stage here is a pair of folding fractions (s_central, s_transverse) that
multiply the full rest fold angles pi - Psi0.
"""

from __future__ import annotations

__all__ = ["folding_stages", "substages"]


def folding_stages(n_steps: int = 5) -> list[tuple[float, float]]:
    """Stages (s_central, s_transverse), alternating central then transverse increments.

    Parameters
    ----------
    n_steps : int
        Increments per crease family (5 gives the paper's 20% steps).

    Returns
    -------
    list of (float, float), length 2 n_steps, ending at (1, 1).

    Examples
    --------
    >>> folding_stages(2)
    [(0.5, 0.0), (0.5, 0.5), (1.0, 0.5), (1.0, 1.0)]
    """
    if n_steps < 1:
        raise ValueError(f"n_steps must be >= 1, got {n_steps}")
    out = []
    for i in range(1, n_steps + 1):
        s = i / n_steps
        out.append((s, (i - 1) / n_steps))
        out.append((s, s))
    return out


def substages(start: tuple[float, float], end: tuple[float, float], n: int) -> list[tuple[float, float]]:
    """n equal sub-steps from ``start`` to ``end`` (used when a stage fails to converge)."""
    return [(start[0] + (end[0] - start[0]) * k / n, start[1] + (end[1] - start[1]) * k / n)
            for k in range(1, n + 1)]
