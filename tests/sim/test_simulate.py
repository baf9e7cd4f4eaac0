"""Whole folding runs on small patterns (kept small: the suite must stay fast)."""

import numpy as np
import pytest

from accordion.pattern import Pattern
from sim.observables import full_sheet, measure_R, psi_edge
from sim.simulate import simulate


@pytest.fixture(scope="module")
def pair():
    p = Pattern(N=3, l=12.0, w=10.0)
    return p, simulate(p, h_mm=5.0, half=True), simulate(p, h_mm=5.0, half=False)


def test_half_and_full_model_agree(pair):
    _, half, full = pair
    assert half.success and full.success
    R_half, R_full = measure_R(half)[0].R, measure_R(full)[0].R
    # issue 3: within 1%; measured agreement ~1e-9 on this pattern
    assert R_half == pytest.approx(R_full, rel=0.01)
    assert half.energy["total"] == pytest.approx(full.energy["total"], rel=0.01)


def test_central_crease_curves_and_creases_fold(pair):
    p, half, _ = pair
    m, pts = measure_R(half)
    assert m.success and np.isfinite(m.R) and m.R > 0
    pe = psi_edge(half)
    assert len(pe["psi_edge_deg"]) == p.N
    vals = np.array(list(pe["psi_edge_deg"].values())).ravel()
    assert np.all((vals > 45) & (vals < 135))  # folded, near the 90 deg rest angle


def test_whole_sheet_from_half_model(pair):
    p, half, full = pair
    x, X, faces, _ = full_sheet(half)
    assert len(x) == len(full.x)
    assert X[:, 1].max() == pytest.approx((p.N + 1) * p.w)
