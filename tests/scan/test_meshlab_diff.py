"""Differential test: our H against pymeshlab's APSS "Mean"/2 on the same meshes.

Issue 6: median relative difference <= 2% away from boundaries at filter scales 2, 5, 10.
MeshLab's normals (angle-weighted, recomputed by pymeshlab) are given to both.
"""

import numpy as np
import pytest

from scan.apss import apss_curvature
from scan.surfaces import saddle, torus
from scan.trust import trusted_mask

pymeshlab = pytest.importorskip("pymeshlab", reason="pymeshlab (the 'test' extra) is not installed")


def _meshlab_mean(V, F, s):
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=V, face_matrix=F.astype(np.int32)))
    ms.apply_filter("compute_curvature_and_color_apss_per_vertex", filterscale=float(s), curvaturetype="Mean")
    m = ms.current_mesh()
    assert m.vertex_number() == len(V)  # no unreferenced vertex was deleted
    return m.vertex_scalar_array().copy(), m.vertex_normal_matrix().copy()


@pytest.fixture(scope="module", params=["torus", "saddle"])
def surface(request):
    if request.param == "torus":
        return torus(n=20000, noise=0.1, rng=np.random.default_rng(3))
    return saddle(n=20000, noise=0.05, rng=np.random.default_rng(4))


@pytest.mark.parametrize("s", [2, 5, 10])
def test_H_is_meshlab_mean_over_two(surface, s):
    ml, normals = _meshlab_mean(surface.vertices, surface.faces, s)
    c = apss_curvature(surface.vertices, normals, filter_scale=s)
    t = trusted_mask(surface.vertices, surface.faces, c)
    rel = np.abs(c.mean - ml / 2) / np.abs(ml / 2)
    med = np.median(rel[t])
    assert med <= 0.02, f"median relative difference {med:.4f} at s={s}"


@pytest.mark.parametrize("s", [2, 5, 10])
def test_with_our_own_normals(surface, s):
    """The library's own path: unit angle-weighted normals (MeshLab's have |n| ~ 2 pi and vary
    with the one-ring; measured difference 0.07-0.45% median on the noisy torus)."""
    from scan.io import vertex_normals

    ml, _ = _meshlab_mean(surface.vertices, surface.faces, s)
    c = apss_curvature(surface.vertices, vertex_normals(surface.vertices, surface.faces), filter_scale=s)
    t = trusted_mask(surface.vertices, surface.faces, c)
    assert np.median((np.abs(c.mean - ml / 2) / np.abs(ml / 2))[t]) <= 0.02
