"""Deformation regime of a simulated equilibrium (paper Figs. 3-6: I single facet, II
faceting, III buckling), with the numbers it was decided on.

The two shape numbers and the rule are :mod:`accordion.regime`'s, shared with the scan
(``scan.regime``) so that an experiment and a simulation are classified alike.  Here they
are read off the mesh: the free-edge crease tips are the mesh nodes at (+-l, i w) of the
rest sheet, and the twist profile is :func:`sim.observables.twist_profile` (the chords
across the face next to the middle transverse crease, at every mesh column).
"""

from __future__ import annotations

import numpy as np

from accordion.regime import BUCKLING_TOL, FACET_CONTRAST, decide_regime, edge_out_of_plane, twist_contrast

__all__ = ["classify_regime", "BUCKLING_TOL", "FACET_CONTRAST"]


def _tips(x, X, pattern, side):
    out = {0: [], 1: []}
    for i in range(1, pattern.N + 1):
        d = np.hypot(X[:, 0] - side * pattern.l, X[:, 1] - i * pattern.w)
        out[i % 2].append(x[int(np.argmin(d))])
    return out


def classify_regime(x: np.ndarray, X: np.ndarray, pattern, twist: dict, decidable: bool = True) -> dict:
    """Regime and its evidence.

    Parameters
    ----------
    x, X : (n, 3) float ndarray, mm
        Whole-sheet equilibrium and rest positions (:func:`sim.observables.full_sheet`).
    pattern : Pattern
    twist : dict
        From :func:`sim.observables.twist_profile`.
    decidable : bool
        False for the coarse N5B8-like mesh: it cannot facet, and its metastable states
        with creases left unfolded put the free-edge tips out of plane without any
        buckling, so the evidence is reported but no regime is decided.

    Returns
    -------
    dict: ``regime`` ('I', 'II', 'III' or None), ``edge_out_of_plane`` [left, right],
    ``edge_asymmetry`` (|left - right| / max: the one-sided onset the paper describes),
    ``twist_contrast``, thresholds and ``basis`` (a sentence).
    """
    L = (pattern.N + 1) * pattern.w
    dev = []
    for side in (-1, 1):
        tips = _tips(x, X, pattern, side)
        dev.append(edge_out_of_plane(tips[1], tips[0], L))
    asym = abs(dev[0] - dev[1]) / max(max(dev), 1e-300)
    # both sides of the central crease, on the face next to the middle crease and (full
    # model) its mirror image: a state that breaks the mirror symmetry is reached as either
    # image, and the pooled contrast does not depend on which
    profiles = [(twist[f"r_{k}_mm"], twist[f"phi_{k}_rad"]) for k in ("left", "right", "left_mirror", "right_mirror")
                if twist.get(f"phi_{k}_rad")]
    contrast = twist_contrast(profiles, pattern.w)
    if not decidable:
        regime, basis = None, ("coarse mesh: it cannot facet, and its unfolded creases move the free edges "
                               "without buckling; regime not decided (the evidence is reported)")
    else:
        regime, basis = decide_regime(dev, contrast)
    return {"regime": regime, "edge_out_of_plane": dev, "edge_asymmetry": float(asym),
            "twist_contrast": contrast, "buckling_tol": BUCKLING_TOL, "facet_contrast": FACET_CONTRAST,
            "basis": basis}
