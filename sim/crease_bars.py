"""Axial bars along the crease lines: the mid-surface strain of thermally folded creases.

The paper's FEM (supplementary, "Folding simulation") folds every crease - a band of the
sheet 2 S0 wide - by heating the top of the band while its bottom stays at the reference
temperature, with an expansion coefficient alpha = +1 /K for a mountain and -1 /K for a
valley.  It reads the fold off the difference of the top and bottom widths
(supplementary, eq:AngleTempTh), pi - Psi0 = A alpha dT S0 / t, with A = 2 from that
geometry and A = 2.8 measured there by simulating single folds (eq:AngleTempSimu).  A
temperature rising from 0 at the bottom to dT at the top also strains the band's
mid-surface, by alpha dT / 2 in every in-plane direction, so along the crease line

    eps_T = (pi - Psi0) t / (2 A S0)     (+ for a mountain, - for a valley),

9.35% at Psi0 = 90 deg and S0 = 3 t, whatever t.  The band cannot take that strain freely:
the faces on both sides hold it.  :func:`thermal_crease_strain` gives eps_T; here each mesh
edge on a crease line is a bar of the band's axial stiffness E t 2 S0 whose rest length
grows with the folding progress s as L0 (1 + s eps), so that the folding of a model with
these bars follows the paper's thermal protocol in the crease's length as well as in its
angle.  The across-band strain (a 2 S0 band widening by 0.056 mm) and the band's thermal
curvature along the crease are not modelled.

The bars are off by default (eps = 0: a real, mechanically folded crease does not change its
length).  Where they are on, the band's material is counted twice over its width 2 S0
inside the triangles next to the crease (their membrane already covers it): the axial
stiffness at the line is over-estimated by about 2 S0 / h, h the element size there.

Energy of a bar (Hooke's law in the engineering strain, a 2-node truss):
W = (EA / 2 L0) (L - Lr)^2, Lr = L0 (1 + s eps); gradient f n on the second node and -f n on
the first, f = (EA / L0)(L - Lr); Hessian blocks +-K,
K = (EA / L0) [n n^T + (1 - Lr / L)(I - n n^T)] (e.g. Bonet & Wood, section 7.4's truss).
Units: mm, N, N mm.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["THERMAL_A", "thermal_crease_strain", "bar_energy"]

#: The paper's measured factor in pi - Psi0 = A alpha dT S0 / t (supplementary, eq:AngleTempSimu).
THERMAL_A = 2.8


def thermal_crease_strain(psi0: float, t: float, S0: float, A: float = THERMAL_A) -> float:
    """Mid-surface strain along a mountain crease folded thermally to ``psi0``.

    Parameters
    ----------
    psi0 : float, radians
        Rest opening angle (pi flat).
    t, S0 : float, mm
        Thickness and crease half-width.
    A : float
        pi - Psi0 = A alpha dT S0 / t (2 from the band's geometry, 2.8 measured by the paper).

    Returns
    -------
    float
        alpha dT / 2 = (pi - psi0) t / (2 A S0); a valley takes the opposite strain.
    """
    return (math.pi - psi0) * t / (2.0 * A * S0)


def bar_energy(x: np.ndarray, nodes: np.ndarray, L0: np.ndarray, EA: np.ndarray,
               rest: np.ndarray, order: int = 2):
    """Energy of axial bars and its derivatives.

    Parameters
    ----------
    x : (n, 3) float ndarray, mm
        Node positions.
    nodes : (b, 2) int ndarray
        End nodes of each bar.
    L0 : (b,) float ndarray, mm
        Lengths in the flat sheet.
    EA : (b,) float ndarray, N
        Axial stiffnesses.
    rest : (b,) float ndarray, mm
        Rest lengths now (L0 (1 + s eps)).
    order : {0, 1, 2}

    Returns
    -------
    energy : (b,) float ndarray, N mm
    grad : (b, 6) float ndarray or None
        With respect to (x_first, x_second).
    hess : (b, 6, 6) float ndarray or None
    """
    d = x[nodes[:, 1]] - x[nodes[:, 0]]
    L = np.linalg.norm(d, axis=1)
    stiff = EA / L0
    e = stiff * 0.5 * (L - rest) ** 2
    if order == 0:
        return e, None, None
    n = d / L[:, None]
    f = (stiff * (L - rest))[:, None] * n
    grad = np.concatenate([-f, f], axis=1)
    if order == 1:
        return e, grad, None
    nn = n[:, :, None] * n[:, None, :]
    K = stiff[:, None, None] * (nn + (1.0 - rest / L)[:, None, None] * (np.eye(3) - nn))
    hess = np.empty((len(L), 6, 6))
    hess[:, :3, :3] = K
    hess[:, 3:, 3:] = K
    hess[:, :3, 3:] = -K
    hess[:, 3:, :3] = -K
    return e, grad, hess
