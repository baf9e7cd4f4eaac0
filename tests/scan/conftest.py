"""Shared generated scans for the scan/ tests (written to a session temp folder)."""

import numpy as np
import pytest
import trimesh

from scan.synthetic import accordion_scan


@pytest.fixture(scope="session")
def accordion_ply(tmp_path_factory):
    """A 38k-vertex generated accordion scan (noise 0.1 mm, 3 holes, 0.5% outliers, random
    pose) as binary PLY, with its truth."""
    A = accordion_scan(rng=np.random.default_rng(0))
    path = tmp_path_factory.mktemp("acc") / "accordion.ply"
    trimesh.Trimesh(A.vertices, A.faces, process=False).export(path)
    return path, A
