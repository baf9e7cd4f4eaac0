"""The regime measured on scans (scan.regime): the twist contrast against the exact one of
the idealised accordion, free-edge tips of a buckled sheet, and the refusals that keep a
ridge that is not the central crease, or a crease traced only in part, from giving an R.
Against the simulation's own regime: tests/scan/test_state_scan.py."""

import io
import json
import math
from contextlib import redirect_stdout

import numpy as np
import pytest
import trimesh

from accordion.regime import BUCKLING_TOL, edge_out_of_plane, twist_contrast
from scan.cli import main
from scan.synthetic import accordion_scan, buckle_free_edges, ideal_twist_contrast


def _analyze(A, tmp_path, *extra, N=9, w=10.0, l=30.0):
    path = tmp_path / "scan.ply"
    trimesh.Trimesh(A.vertices, A.faces, process=False).export(path)
    buf = io.StringIO()
    with redirect_stdout(buf):
        code = main([str(path), "--N", str(N), "--w-mm", str(w), "--l-mm", str(l), "--json", "--quiet", *extra])
    return code, json.loads(buf.getvalue())


def surface(S, U, R=60.0, N=9, w=10.0, flank_deg=30.0, pleat=0.09):
    """A point of :func:`scan.synthetic.accordion_scan`'s surface (unposed), from its
    formula: arc length S along the ridge (0 at the middle), U across it."""
    a = math.radians(flank_deg)
    L = (N + 1) * w
    C = np.array([0.0, R * math.sin(S / R), R * math.cos(S / R) - R])
    Nc = np.array([0.0, -math.sin(S / R), -math.cos(S / R)])
    tri = 1.0 - 2.0 * abs(((S + L / 2) / w + 1.0) % 2.0 - 1.0)
    return C + math.cos(a) * U * np.array([1.0, 0, 0]) + math.sin(a) * abs(U) * Nc + pleat * U * tri * Nc


def exact_contrast(w=10.0, l=30.0, pleat=0.09):
    """Twist contrast of the idealised surface: the chord between the transverse creases
    bounding the middle face (S = -w .. 0) at distance d from the ridge, against d."""
    d = np.linspace(0.0, l, 301)
    ch = np.array([surface(0.0, u, pleat=pleat) - surface(-w, u, pleat=pleat) for u in d])
    ch /= np.linalg.norm(ch, axis=1, keepdims=True)
    phi = np.arctan2(np.linalg.norm(np.cross(ch, ch[0]), axis=1), ch @ ch[0])
    return twist_contrast([(d, phi)], w)


def test_the_generators_exact_contrast_is_the_formulas():
    # scan.synthetic.ideal_twist_contrast (used by benchmarks/scan_regime.py) against the
    # surface written out here independently
    for pleat in (0.05, 0.09, 0.2):
        assert ideal_twist_contrast(pleat=pleat) == pytest.approx(exact_contrast(pleat=pleat), rel=1e-9)


@pytest.mark.parametrize("pleat", [0.09, 0.2])
def test_twist_contrast_of_the_idealised_accordion(tmp_path, pleat):
    """Noise 0.1 mm, 3 holes, 0.5% outliers, random pose; seeds 0-2.  Measured
    (2026-12-12): pleat 0.09: 0.88, 0.90, 0.83 against 0.90; pleat 0.2: 1.28, 1.21, 1.25
    against 1.37 (the scan's r is the 3D distance to the crease, a few % short of the
    surface distance the formula uses)."""
    exact = exact_contrast(pleat=pleat)
    for seed in range(3):
        A = accordion_scan(pleat=pleat, rng=np.random.default_rng(seed))
        code, d = _analyze(A, tmp_path)
        assert code == 0, d
        ev = d["regime_evidence"]
        assert ev["twist_contrast"] == pytest.approx(exact, rel=0.15)
        lo, hi = ev["twist_contrast_ci95"]
        assert lo < ev["twist_contrast"] < hi
        assert d["regime"] == "I"  # below the faceting threshold, free edges on their arcs
        # far below the buckling threshold (measured 0.0004-0.0041 on seeds 0-2, pleat 0.09)
        assert max(ev["edge_out_of_plane"]) < 0.25 * BUCKLING_TOL
        assert ev["n_junction_folds"] >= 8


def test_buckled_free_edges_read_as_regime_III(tmp_path):
    """The idealised accordion with its outer halves waved out of plane along the edge
    (amplitude 8 mm at the free edges, 1.5 waves along the 100 mm sheet): the odd and even
    tips leave their planes by 2-3% of (N+1) w.  Measured (2026-12-12): 0.0225 and 0.0295
    against the exact tips' 0.0224 and 0.0289."""
    A = accordion_scan(pose=False, rng=np.random.default_rng(4))
    B = buckle_free_edges(A, amplitude=8.0, waves=1.5)
    x1 = np.abs(A.vertices[:, 0]).max()
    x0 = 0.4 * x1
    code, d = _analyze(B, tmp_path)
    assert code == 0, d
    ev = d["regime_evidence"]
    assert d["regime"] == "III"
    # the exact tips, displaced the same way
    expect = []
    for side in (-1, 1):
        tips = np.array([surface(-50.0 + i * 10.0, side * 30.0) for i in range(1, 10)])
        ft = np.clip((np.abs(tips[:, 0]) - x0) / (x1 - x0), 0, 1) ** 2
        tips[:, 0] += 8.0 * ft * np.sin(3 * np.pi * tips[:, 1] / 100.0)
        expect.append(edge_out_of_plane(tips[0::2], tips[1::2], 100.0))
    assert max(expect) > BUCKLING_TOL
    assert sorted(ev["edge_out_of_plane"]) == pytest.approx(sorted(expect), rel=0.1)


def test_a_fold_without_transverse_creases_is_refused(tmp_path):
    """A sheet folded once (no pleats) given as an N = 9 accordion: the ridge is found, but
    no junction shows a transverse fold, so it is not an accordion's central crease."""
    A = accordion_scan(pleat=0.0, rng=np.random.default_rng(1))
    code, d = _analyze(A, tmp_path)
    assert code == 3
    assert "junctions" in d["error"]


def test_nearest_crease_sample_matches_the_full_kd_tree_search():
    """The coarse-then-local search for material coordinates gives the full KD-tree's
    nearest sample wherever the distance along the crease has one minimum: every point
    within 20 mm of the crease (of a noisy, curved accordion scan), and nearly all beyond."""
    from scipy.spatial import cKDTree

    from accordion.polyline import densify
    from scan.regime import _nearest_sample

    A = accordion_scan(R=60.0, N=9, w=10.0, l=30.0, spacing=0.6, noise=0.05, rng=np.random.default_rng(5))
    dense = densify(A.crease, 40)
    s_dense = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))])
    got = _nearest_sample(A.vertices, dense, s_dense)
    dist, ref = cKDTree(dense).query(A.vertices)
    near = dist < 20.0
    np.testing.assert_array_equal(got[near], ref[near])
    assert np.mean(got == ref) > 0.995
    np.testing.assert_allclose(np.linalg.norm(A.vertices - dense[got], axis=1), dist, atol=0.1)
