"""Scans of simulated states (issue 6: the generator takes simulator states as well as
idealised geometry).  On such a state every crease is as sharp as the central one, so
the crease tracer can lose its way at the vertices; analyze-scan must then refuse
(exit 3) rather than print a wrong R."""

import json

import numpy as np
import pytest
import trimesh

from accordion.measure import measure_crease
from accordion.pattern import Pattern
from compare.simulation import run_simulation
from scan.cli import main
from scan.synthetic import scan_of_state


@pytest.fixture(scope="module")
def state():
    sim = run_simulation(Pattern.from_mm_deg(5, 30.0, 14.3, psi0_deg=120.0), "medium", h_mm=14.3 / 1.5)
    assert sim is not None
    return sim


def test_scan_of_state_keeps_the_surface_and_its_truth(state):
    A = scan_of_state(state.vertices, state.faces, state.crease, 5, 14.3, 30.0, spacing=0.8, noise=0.0,
                      n_holes=0, outlier_fraction=0.0, pose=False)
    edges = np.linalg.norm(A.vertices[A.faces[:, 0]] - A.vertices[A.faces[:, 1]], axis=1)
    assert edges.max() <= 0.8 + 1e-9
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(state.vertices.astype(np.float32)),
                        o3d.core.Tensor(state.faces.astype(np.uint32)))
    dist = scene.compute_distance(o3d.core.Tensor(A.vertices[::20].astype(np.float32))).numpy()
    assert dist.max() < 1e-4  # midpoint subdivision does not move the surface (float32 distances)
    assert A.R == pytest.approx(measure_crease(state.crease, N=5, w=14.3).R, rel=1e-12)
    tm = trimesh.Trimesh(A.vertices, A.faces, process=False)
    assert not tm.is_watertight  # an open sheet ...
    pieces = trimesh.graph.connected_components(tm.face_adjacency, nodes=np.arange(len(A.faces)))
    assert len(pieces) == 1  # ... in one piece


@pytest.mark.parametrize("seed", [1, 2])
def test_analyze_scan_of_a_simulated_state_is_right_or_refuses(state, tmp_path, capsys, seed):
    from scipy.spatial import cKDTree

    A = scan_of_state(state.vertices, state.faces, state.crease, 5, 14.3, 30.0, spacing=0.6, noise=0.1,
                      rng=np.random.default_rng(seed))
    path = tmp_path / "state_scan.ply"
    trimesh.Trimesh(A.vertices, A.faces, process=False).export(path)
    code = main([str(path), "--N", "5", "--w-mm", "14.3", "--l-mm", "30", "--json", "--quiet"])
    r = json.loads(capsys.readouterr().out)
    assert code in (0, 3)
    if code == 3:
        assert "crease" in r["error"]
        return
    assert r["R_mm"] == pytest.approx(A.R, rel=0.02)
    d = cKDTree(A.crease).query(np.asarray(r["crease_points"]))[0]
    assert d.max() < 0.3
