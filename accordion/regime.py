"""The deformation regime (paper Figs. 3-6: I single facet, II faceting, III buckling)
decided from two shape numbers, the same for a simulated state and a scan.

* Buckling (III): the free edges stop lying on a smooth planar arch.  The tips of the
  transverse creases at each free edge are split into odd and even creases (they sit at
  two heights of the zigzag); the rms distance of each set to its SVD plane, divided by
  the edge length (N+1) w, is ``edge_out_of_plane`` (:func:`edge_out_of_plane`).  Buckled
  when it exceeds ``BUCKLING_TOL`` on either side.
* Faceting (II): the paper (Fig. 5a) finds the twist eta = w dphi/ds constant along a
  single-facet face and concentrated in a boundary layer next to the central crease when
  faces facet.  ``twist_contrast`` (:func:`twist_contrast`) is the mean eta over s < w
  divided by the mean eta over w < s < l, both means taken over length (the rotation
  phi(w) - phi(0) over w, against phi(l) - phi(w) over l - w), so that it does not
  depend on where a mesh or a scan happens to sample the face.  Faceting when it exceeds
  ``FACET_CONTRAST``.

The two thresholds are heuristics chosen here, not calibrated against the paper's
classification; the numbers are reported with the regime so that a reader can apply
their own.
"""

from __future__ import annotations

import numpy as np

from .plane import fit_plane

__all__ = ["BUCKLING_TOL", "FACET_CONTRAST", "rotation_profile", "twist_contrast", "edge_out_of_plane",
           "decide_regime"]

BUCKLING_TOL = 0.02
FACET_CONTRAST = 2.0


def rotation_profile(directions: np.ndarray) -> np.ndarray:
    """Rotation of a sequence of directions away from the first, radians.

    Parameters
    ----------
    directions : (k, 3) float ndarray
        Directions of the material line across a face (from one transverse crease to the
        next) at increasing distances from the central crease; any length, same sense.

    Returns
    -------
    (k,) float ndarray
        phi: the angle between each direction and the first.  A face twists about a
        nearly fixed axis, so this is the accumulated rotation whose derivative is the
        paper's twist (Eq. 4: eta = w dphi/ds); unlike a sum of the angles between
        neighbours it does not add up the measurement noise of every step.
    """
    d = np.asarray(directions, float)
    # atan2(|a x b|, a . b): accurate for small angles too (arccos is not)
    return np.arctan2(np.linalg.norm(np.cross(d, d[0]), axis=1), d @ d[0])


def twist_contrast(profiles, w: float) -> float | None:
    """Mean twist next to the central crease over the mean twist beyond, by length.

    Parameters
    ----------
    profiles : sequence of (s, phi) pairs
        One per face side measured: s (k,) increasing distances from the central crease,
        mm, at which the rotation phi (k,) of the across-face direction is known,
        radians (:func:`rotation_profile`).
    w : float, mm
        Face width: the near zone is s < w, the far zone w < s < s[-1].

    Returns
    -------
    float or None
        mean over profiles of (phi(w) - phi(s0)) / (w - s0), divided by the mean of
        (phi(s_end) - phi(w)) / (s_end - w), phi interpolated linearly at w; profiles
        that do not straddle w are skipped; None when none is left or the far twist is
        not positive.
    """
    near, far = [], []
    for s, phi in profiles:
        s = np.asarray(s, float)
        phi = np.asarray(phi, float)
        if len(s) < 3 or not (s[0] < w < s[-1]):
            continue
        pw = float(np.interp(w, s, phi))
        near.append((pw - phi[0]) / (w - s[0]))
        far.append((phi[-1] - pw) / (s[-1] - w))
    if not far or not np.mean(far) > 0:
        return None
    return float(np.mean(near) / np.mean(far))


def edge_out_of_plane(tips_odd, tips_even, length: float) -> float:
    """The larger plane rms of the odd and even free-edge crease tips, over ``length``.

    Parameters
    ----------
    tips_odd, tips_even : (k, 3) float array-likes, mm
        Tips of the odd- and even-numbered transverse creases at one free edge.  A set
        of fewer than 4 tips (always a plane within 3 points) counts as 0.
    length : float, mm
        (N+1) w.
    """
    dev = 0.0
    for P in (tips_odd, tips_even):
        P = np.asarray(P, float).reshape(-1, 3)
        if len(P) >= 4:
            dev = max(dev, float(fit_plane(P).rms))
    return dev / length


def decide_regime(edge_dev, contrast: float | None) -> tuple[str | None, str]:
    """The regime from the two shape numbers, with a sentence saying why.

    Parameters
    ----------
    edge_dev : sequence of float or None
        :func:`edge_out_of_plane` of each free edge (None where not measured).
    contrast : float or None
        :func:`twist_contrast` (None where not measured).

    Returns
    -------
    (regime, basis) : ('I', 'II', 'III' or None, str)
    """
    dev = [d for d in edge_dev if d is not None and np.isfinite(d)]
    if dev and max(dev) > BUCKLING_TOL:
        return "III", f"free-edge crease tips leave their plane by {max(dev):.3g} (N+1)w"
    if not dev:
        return None, "free-edge crease tips not found: buckling cannot be excluded"
    if contrast is None:
        return None, "no twist profile across the face (coarse mesh, l < w or no data): faceting not measurable"
    if contrast > FACET_CONTRAST:
        return "II", f"twist concentrated near the central crease (contrast {contrast:.3g})"
    return "I", f"twist nearly uniform along the face (contrast {contrast:.3g})"
