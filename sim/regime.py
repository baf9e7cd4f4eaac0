"""Deformation regime (paper Figs. 3-6: I single facet, II faceting, III buckling) decided
from the equilibrium shape, with the numbers it was decided on.

* Buckling (III): the free edges stop lying on a smooth planar arch.  The tips of the
  transverse creases at each free edge are split into odd and even creases (they sit at two
  heights of the zigzag); the rms distance of each set to its SVD plane, divided by the
  edge length (N+1) w, is ``edge_out_of_plane``.  Buckled when it exceeds
  ``BUCKLING_TOL`` on either side; ``edge_asymmetry`` = |left - right| / max reports the
  one-sided onset the paper describes.
* Faceting (II): the paper (Fig. 5a) finds the twist eta constant along a single-facet face
  and concentrated in a boundary layer next to the central crease when faces facet.
  ``twist_contrast`` = mean eta over s < w divided by mean eta over s > w (needs l > 2 w);
  faceting when it exceeds ``FACET_CONTRAST``.

The two thresholds are heuristics chosen here, not calibrated against the paper's
classification; the numbers are reported so that a reader can apply their own.
"""

from __future__ import annotations

import numpy as np

from accordion.plane import fit_plane

__all__ = ["classify_regime", "BUCKLING_TOL", "FACET_CONTRAST"]

BUCKLING_TOL = 0.02
FACET_CONTRAST = 2.0


def _tips(x, X, pattern, side):
    out = {0: [], 1: []}
    for i in range(1, pattern.N + 1):
        d = np.hypot(X[:, 0] - side * pattern.l, X[:, 1] - i * pattern.w)
        out[i % 2].append(x[int(np.argmin(d))])
    return out


def _out_of_plane(points) -> float:
    P = np.asarray(points, float)
    if len(P) < 4:
        return 0.0
    return float(fit_plane(P).rms)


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
    ``edge_asymmetry``, ``twist_contrast``, thresholds and ``basis`` (a sentence).
    """
    L = (pattern.N + 1) * pattern.w
    dev = []
    for side in (-1, 1):
        tips = _tips(x, X, pattern, side)
        dev.append(max(_out_of_plane(tips[0]), _out_of_plane(tips[1])) / L)
    asym = abs(dev[0] - dev[1]) / max(max(dev), 1e-300)
    contrast = None
    if twist.get("s_mm") and twist.get("eta_right"):
        s = np.asarray(twist["s_mm"])
        eta = 0.5 * (np.asarray(twist["eta_right"]) + np.asarray(twist["eta_left"]))
        near, far = eta[s < pattern.w], eta[s > pattern.w]
        if near.size and far.size and far.mean() > 0:
            contrast = float(near.mean() / far.mean())
    if not decidable:
        regime, basis = None, ("coarse mesh: it cannot facet, and its unfolded creases move the free edges "
                               "without buckling; regime not decided (the evidence is reported)")
    elif max(dev) > BUCKLING_TOL:
        regime, basis = "III", f"free-edge crease tips leave their plane by {max(dev):.3g} (N+1)w"
    elif contrast is None:
        regime, basis = None, "no twist profile (coarse mesh or l < 2 w): faceting not measurable"
    elif contrast > FACET_CONTRAST:
        regime, basis = "II", f"twist concentrated near the central crease (contrast {contrast:.3g})"
    else:
        regime, basis = "I", f"twist nearly uniform along the face (contrast {contrast:.3g})"
    return {"regime": regime, "edge_out_of_plane": dev, "edge_asymmetry": float(asym),
            "twist_contrast": contrast, "buckling_tol": BUCKLING_TOL, "facet_contrast": FACET_CONTRAST,
            "basis": basis}
