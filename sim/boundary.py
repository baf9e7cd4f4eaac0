"""Supports that remove the rigid-body modes (and the mirror condition of a half model).

Supplementary "Folding simulation" of the paper: all three constraints sit on the middle
transverse crease (N+1)/2, whose centre line is a mirror plane; one free-edge end point has
no displacement and the other moves only along the line through the two.  Here, in the
frame of the flat sheet (the constraints only fix the frame, they transmit no force):

* half model (odd N): every node on the mirror plane y = y_m keeps y = y_m; the vertex
  (0, y_m) keeps x and z (translations), the free-edge node (l, y_m) keeps z (rotation
  about the plane's normal line).  3 rigid modes of a mirror-symmetric body, 3 constraints.
* full model (any N): the central-crease node nearest the middle keeps x, y, z; the
  free-edge node (l, same y) keeps y and z; the next central-crease node keeps z.  Six
  constraints for six rigid modes (statically determinate, so no reaction forces).
"""

from __future__ import annotations

import numpy as np

from .mesh import Mesh

__all__ = ["rigid_constraints"]


def rigid_constraints(mesh: Mesh, l: float) -> np.ndarray:
    """Fixed DOF indices (3 * node + component) of a mesh of the accordion.

    Parameters
    ----------
    mesh : Mesh
        From :func:`sim.mesh.accordion_mesh`.
    l : float, mm
        Face length (the free edges are x = -l, l).

    Returns
    -------
    (f,) int ndarray, sorted.
    """
    X = mesh.vertices
    used = mesh.in_faces
    il = int(np.argmin(np.abs(mesh.xs - l)))
    if mesh.mirror_y is not None:
        jm = len(mesh.ys) - 1
        on = np.flatnonzero((np.abs(X[:, 1] - mesh.mirror_y) < 1e-9) & used)
        a = int(on[np.argmin(np.abs(X[on, 0]))])  # the vertex, or the hole's edge
        fixed = [3 * on + 1, [3 * a, 3 * a + 2], [3 * mesh.corner(il, jm) + 2]]
    else:
        jc = int(np.argmin(np.abs(mesh.ys - 0.5 * mesh.ys[-1])))
        col = np.flatnonzero((np.abs(X[:, 0]) < 1e-9) & used)
        col = col[np.argsort(np.abs(X[col, 1] - mesh.ys[jc]))]
        a, c = int(col[0]), int(col[1])
        b = mesh.corner(il, int(np.argmin(np.abs(mesh.ys - X[a, 1]))))
        fixed = [[3 * a, 3 * a + 1, 3 * a + 2], [3 * b + 1, 3 * b + 2], [3 * c + 2]]
    orphans = np.flatnonzero(~used)  # grid nodes inside holes: no stiffness, keep them still
    fixed.append((3 * orphans[:, None] + np.arange(3)).ravel())
    return np.unique(np.concatenate([np.asarray(f, int).ravel() for f in fixed]))
