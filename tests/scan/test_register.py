"""Two overlapping partial scans, one in a random pose: registered and fused, or refused.

The object is a bumpy sheet without symmetries: a generated accordion is self-similar
(sliding along its arc by two face widths, or turning it by 180 deg, maps it onto itself),
so that partial views of it cannot be registered without markers - which the registration
must detect and say, rather than fuse the views in a wrong place.
"""

import numpy as np
import pytest

from accordion.synthetic import rotation_matrix
from scan.io import RawScan
from scan.register import RegistrationError, fuse_scans, register_pair
from scan.surfaces import grid_faces


def _bumpy(n=120, size=80.0, seed=0):
    rng = np.random.default_rng(seed)
    x = np.linspace(-size / 2, size / 2, n)
    X, Y = np.meshgrid(x, x, indexing="ij")
    Z = np.zeros_like(X)
    for _ in range(12):
        cx, cy = rng.uniform(-size / 2, size / 2, 2)
        Z += rng.uniform(-6, 6) * np.exp(-((X - cx) ** 2 + (Y - cy) ** 2) / (2 * rng.uniform(4, 10) ** 2))
    V = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
    return V + 0.03 * rng.standard_normal(V.shape), grid_faces(n, n)


def _part(V, F, keep):
    new = np.full(len(V), -1)
    new[keep] = np.arange(keep.sum())
    F = F[np.all(keep[F], axis=1)]
    return V[keep], new[F]


def test_two_partial_scans_are_fused():
    V, F = _bumpy()
    V1, F1 = _part(V, F, V[:, 0] < 15)  # 70% each, 30 mm overlap
    V2, F2 = _part(V, F, V[:, 0] > -15)
    Q = rotation_matrix(np.array([0.3, -1.0, 0.5]), 1.1)
    T = np.array([40.0, -25.0, 10.0])
    fused, regs = fuse_scans([RawScan(V1, F1), RawScan(V2 @ Q.T + T, F2)])
    assert len(fused.vertices) == len(V1) + len(V2)
    assert fused.faces.max() == len(V1) + len(V2) - 1
    err = np.linalg.norm(fused.vertices[len(V1):] - V2, axis=1)
    assert np.median(err) < 0.1, np.median(err)  # noise 0.03 mm per axis, spacing 0.67 mm
    assert regs[1].fitness > 0.3
    assert regs[1].problem is None and regs[1].n_distinct == 1 and regs[1].n_hypotheses > 1


def _accordion_views(frac):
    from scan.synthetic import accordion_scan

    A = accordion_scan(R=80.0, N=9, w=10.0, l=30.0, spacing=0.6, noise=0.05, rng=np.random.default_rng(1))
    d = A.crease[-1] - A.crease[0]
    u = (A.vertices - A.vertices.mean(0)) @ (d / np.linalg.norm(d))
    cut = (frac - 0.5) * np.ptp(u)
    return A.vertices[u < cut], A.vertices[u > -cut]


@pytest.mark.parametrize("frac", [0.7, 0.85])
def test_self_similar_views_are_not_fused_in_a_wrong_place(frac):
    """Two views of an accordion, each 70% (85%) of its length: single RANSAC runs land
    18-52 mm from the truth in most seeds (measured, scan/register.py).  The result must be
    either within the noise of the truth or refused - never a wrong place."""
    V1, V2 = _accordion_views(frac)
    Q = rotation_matrix(np.array([0.3, -1.0, 0.5]), 1.1)
    moved = V2 @ Q.T + np.array([40.0, -25.0, 10.0])
    r = register_pair(moved, V1)
    err = float(np.median(np.linalg.norm(r.apply(moved) - V2, axis=1)))
    if r.problem is None:
        assert err < 0.2, (err, r)
    else:
        assert r.n_distinct > 1 or r.rmse_mm > 0.5 * r.icp_distance_mm
    if frac == 0.7:  # measured: no seed finds the truth here, so it must be refused
        assert r.problem is not None
        with pytest.raises(RegistrationError, match="self-similar|no alignment fits"):
            fuse_scans([RawScan(V1, None), RawScan(moved, None)])


def test_too_little_overlap_is_refused():
    """A 10 mm overlap of an 80 mm bumpy sheet: every seed ends in a wrong place (RMS near
    the ICP distance, i.e. random correspondences)."""
    V, F = _bumpy()
    V1, F1 = _part(V, F, V[:, 0] < 5)
    V2, F2 = _part(V, F, V[:, 0] > -5)
    with pytest.raises(RegistrationError, match="no alignment fits|self-similar"):
        fuse_scans([RawScan(V1, F1), RawScan(V2 + np.array([5.0, 3.0, 1.0]), F2)])


def test_cli_fuses_several_scans(tmp_path, capsys):
    import json

    import trimesh

    from scan.cli import main

    V, F = _bumpy(n=90)
    V1, F1 = _part(V, F, V[:, 0] < 15)
    V2, F2 = _part(V, F, V[:, 0] > -15)
    Q = rotation_matrix(np.array([1.0, 0.2, 0.1]), 0.6)
    p1, p2 = tmp_path / "a.ply", tmp_path / "b.stl"
    trimesh.Trimesh(V1, F1, process=False).export(p1)
    trimesh.Trimesh(V2 @ Q.T, F2, process=False).export(p2)
    code = main([str(p1), str(p2), "--curvature-only", "--json", "--out", str(tmp_path / "o")])
    out = capsys.readouterr()
    assert code == 0, out.err
    d = json.loads(out.out)
    assert d["n_scans"] == 2 and len(d["registration"]) == 2
    assert d["n_vertices"] == len(V1) + 3 * len(F2)  # STL: three corners per triangle
    assert d["registration"][1]["rmse_mm"] < 0.2
