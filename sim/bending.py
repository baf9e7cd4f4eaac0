"""Face bending: the quadratic (isometric) discrete-shell energy of Bergou et al.

E_b = (B/2) sum_v |(L x)_v|^2 / A_v = (1/2) x^T K x,  K = B L^T M^-1 L  (per coordinate)

with L the cotangent Laplacian of the flat rest mesh, A_v the circumcentric area of v,
and the sum over vertices *inside* a face (not on a crease line
nor on the sheet's boundary).  For an isometric deformation of a flat sheet (L x)_v is
A_v times the mean-curvature normal 2 H n, so E_b approximates (B/2) int (2H)^2 dA, the
plate energy (B/2) int (trS)^2 - 2(1-nu) det S of a developable surface (det S = 0).
Bending a sheet into a cylinder of curvature c stores (B/2) c^2 per area, for any direction
of the cylinder on the mesh (exactly on square crossed cells; measured in
tests/sim/test_calibration.py); non-isometric modes (Gaussian curvature) are resisted by the
membrane, as they are in a thin sheet.  Leaving out crease and boundary vertices lets the
two sides of a crease bend independently and keeps the energy invariant under rigid motions
(the cotan Laplacian annihilates linear functions at interior vertices of a flat mesh).

Reference: M. Bergou, M. Wardetzky, D. Harmon, D. Zorin, E. Grinspun (2006), "A quadratic
bending model for inextensible surfaces", SGP, doi:10.2312/SGP/SGP06/227-230.
Units: B in N mm, lengths mm, energies N mm.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = ["cotan_laplacian", "bending_matrix"]


def cotan_laplacian(vertices: np.ndarray, faces: np.ndarray) -> tuple[sp.csr_matrix, np.ndarray]:
    """Cotangent Laplacian and barycentric vertex areas of a flat rest mesh.

    Parameters
    ----------
    vertices : (n, 3) float ndarray, mm
    faces : (m, 3) int ndarray

    Returns
    -------
    L : (n, n) CSR matrix
        (L x)_v = sum_j (cot a_vj + cot b_vj)/2 (x_j - x_v); zero on linear x at interior v.
    area : (n,) float ndarray, mm^2
        Circumcentric (Voronoi) area sum_j w_vj |x_j - x_v|^2 / 4, the area consistent
        with L on non-obtuse meshes (exact for a quadratic on the 5-point stencil).
    """
    n = len(vertices)
    P = vertices[faces]
    rows, cols, vals = [], [], []
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        u = P[:, j] - P[:, i]
        v = P[:, k] - P[:, i]
        cot = np.einsum("ij,ij->i", u, v) / np.linalg.norm(np.cross(u, v), axis=1)
        # the angle at vertex i weighs the opposite edge (j, k)
        rows += [faces[:, j], faces[:, k]]
        cols += [faces[:, k], faces[:, j]]
        vals += [0.5 * cot, 0.5 * cot]
    W = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
    L = W - sp.diags(np.asarray(W.sum(axis=1)).ravel())
    Wc = W.tocoo()
    d2 = np.sum((vertices[Wc.row] - vertices[Wc.col]) ** 2, axis=1)
    area = np.bincount(Wc.row, weights=Wc.data * d2 / 4.0, minlength=n)
    return L.tocsr(), area


def bending_matrix(vertices: np.ndarray, faces: np.ndarray, inside: np.ndarray, B: float) -> sp.csr_matrix:
    """Constant stiffness matrix K of the face bending energy (1/2) x^T K x.

    Parameters
    ----------
    vertices : (n, 3) float ndarray, mm
        Flat rest positions.
    faces : (m, 3) int ndarray
    inside : (n,) bool ndarray
        Vertices whose Laplacian enters the energy (inside a face).
    B : float, N mm
        Plate bending modulus E t^3 / 12 (1 - nu^2).

    Returns
    -------
    (3n, 3n) CSR matrix, N/mm, DOFs ordered node-major (x0, y0, z0, x1, ...).
    """
    L, area = cotan_laplacian(vertices, faces)
    Li = L[np.flatnonzero(inside)]
    K1 = (Li.T @ sp.diags(B / area[inside]) @ Li).tocsr()
    return sp.kron(K1, sp.identity(3), format="csr")
