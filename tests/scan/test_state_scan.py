"""Scans of simulated states (issue 6: the generator takes simulator states as well as
idealised geometry).  On such a state every crease is as sharp as the central one, so
the crease tracer can lose its way at the vertices; analyze-scan must then refuse
(exit 3) rather than print a wrong R."""

import json
from pathlib import Path

import numpy as np
import pytest
import trimesh

from accordion.measure import measure_crease
from accordion.pattern import Pattern
from accordion.polyline import densify
from compare.simulation import SimShape, truth_state
from scan.cli import main
from scan.synthetic import scan_of_state

DATA = Path(__file__).with_name("data")


def stored_state(name: str) -> SimShape:
    """A simulated state kept as a file (tests/scan/data/state_*.npz: the whole sheet's
    vertices and faces, its flat-sheet positions and central crease, mm), for a regression
    test whose surface must not move when the simulator does.  The N5_l70 file: made
    2026-12-14 with the code of 95c16fb (the test using it says why).  The two 2026-12-13
    files: made 2026-12-14 with the code
    of 7d199c4 (`compare.simulation.truth_state(..., "medium", h_mm=w / 1.5)`), the last
    before the saddle search was fixed (docs/sim.md "The saddle search could miss a saddle"):
    its states are stable equilibria (no eigenvalue below the saddle threshold) reached along
    a path that stayed on saddles the search had missed; the fixed search reaches others."""
    z = np.load(DATA / f"state_{name}.npz")
    return SimShape({"crease_points": z["crease"].tolist(), "R_mm": float(z["R_mm"])}, z["vertices"],
                    z["faces"].astype(np.int64), None, z["rest_vertices"])


def crease_distances(A, r) -> np.ndarray:
    """Distances (mm) of an analyze-scan result's crease points from the scan's true crease
    (densified 50x), one per point."""
    from scipy.spatial import cKDTree

    return cKDTree(densify(A.crease, 50)).query(np.asarray(r["crease_points"]))[0]


def scene_distance(V, F, points):
    """Distances (mm) of points to the triangle mesh (V, F), open3d ray-casting scene."""
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(np.asarray(V, np.float32)), o3d.core.Tensor(np.asarray(F, np.uint32)))
    return scene.compute_distance(o3d.core.Tensor(np.asarray(points, np.float32))).numpy()


@pytest.fixture(scope="module")
def state():
    sim = truth_state(Pattern.from_mm_deg(5, 30.0, 14.3, psi0_deg=120.0), "medium", h_mm=14.3 / 1.5)
    assert sim is not None
    return sim


def test_scan_of_state_keeps_the_surface_and_its_truth(state):
    A = scan_of_state(state.vertices, state.faces, state.rest_vertices, state.crease, 5, 14.3, 30.0,
                      spacing=0.8, noise=0.0, n_holes=0, outlier_fraction=0.0, pose=False)
    edges = np.linalg.norm(A.vertices[A.faces[:, 0]] - A.vertices[A.faces[:, 1]], axis=1)
    assert edges.max() <= 0.8 * np.sqrt(2) + 1e-9  # grid cells of at most 0.8 mm (flat sheet), isometric map
    dist = scene_distance(state.vertices, state.faces, A.vertices[::20])
    assert dist.max() < 1e-4  # the samples lie on the simulated surface (float32 distances)
    assert A.R == pytest.approx(measure_crease(densify(state.crease, 20), N=5, w=14.3).R, rel=1e-12)
    assert A.R == pytest.approx(state.summary["R_mm"], rel=0.01)  # the simulation's own R
    # the crease lies on the sampled surface: grid lines run along the creases
    d = scene_distance(A.vertices, A.faces, A.crease)
    assert d.max() < 1e-3
    tm = trimesh.Trimesh(A.vertices, A.faces, process=False)
    assert not tm.is_watertight  # an open sheet ...
    pieces = trimesh.graph.connected_components(tm.face_adjacency, nodes=np.arange(len(A.faces)))
    assert len(pieces) == 1  # ... in one piece


def analyze_state(S, N, w, l, tmp_path, capsys, seed):
    """A scan of the state S (0.6 mm grid, 0.1 mm noise, the generator's holes, outliers and
    pose, ``seed``) through analyze-scan in-process with the pattern given: (scan, exit
    code, JSON)."""
    A = scan_of_state(S.vertices, S.faces, S.rest_vertices, S.crease, N, w, l, spacing=0.6, noise=0.1,
                      rng=np.random.default_rng(seed))
    path = tmp_path / "state_scan.ply"
    trimesh.Trimesh(A.vertices, A.faces, process=False).export(path)
    code = main([str(path), "--N", str(N), "--w-mm", f"{w:g}", "--l-mm", f"{l:g}", "--json", "--quiet"])
    return A, code, json.loads(capsys.readouterr().out)


def _analyze(state, tmp_path, capsys, seed):
    return analyze_state(state, 5, 14.3, 30.0, tmp_path, capsys, seed)


@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_analyze_scan_of_a_simulated_state_is_near_or_refuses(state, tmp_path, capsys, seed):
    """Never a wrong crease: before the crease checks, seeds 2 and 4 printed R = 14-22 mm
    for 88 mm (a path turning onto a transverse crease); with the flank-line apex alone R
    came out 5.5-6.3% high.  Measured now (apex from the points next to it, even sampling,
    ends reached): seeds 1-3 R within 0.5%, crease median 0.06-0.09 mm, max 0.38-0.49 mm
    (at the junctions); seed 4 refused (crease found too short).  The bounds below are the
    issue's 2% for R and, for the crease, what holds with margin (the 0.3 mm max is the
    xfail test below)."""

    A, code, r = _analyze(state, tmp_path, capsys, seed)
    assert code in (0, 3)
    if code == 3:
        assert "crease" in r["error"]
        return
    assert r["R_mm"] == pytest.approx(A.R, rel=0.02)
    d = crease_distances(A, r)
    assert np.median(d) < 0.15
    assert d.max() < 1.0
    # the regime, measured on the scan as on the simulation (accordion.regime): the same
    # one, and the twist contrast near the simulation's own (measured: 1.65, 1.67, 1.65
    # for seeds 1-3 against 1.76; the free edges have too few tips at N = 5 to tilt)
    ev, sim_ev = r["regime_evidence"], state.summary["regime_evidence"]
    assert r["regime"] == state.summary["regime"] == "I"
    assert ev["twist_contrast"] == pytest.approx(sim_ev["twist_contrast"], rel=0.15)
    assert ev["n_junction_folds"] == 5


def test_a_crease_traced_only_in_part_is_refused(state, tmp_path, capsys):
    """The scan's sheet ends cut back by 5 mm each (the pattern still says (N+1) w =
    85.8 mm): the crease found covers ~80% of it, and this crease's R moves by ~0.25% per
    % left out (its ends curve most), so its R would be several % off: refused, with the
    estimate in the message."""
    from scipy.spatial import cKDTree

    A = scan_of_state(state.vertices, state.faces, state.rest_vertices, state.crease, 5, 14.3, 30.0,
                      spacing=0.6, noise=0.1, rng=np.random.default_rng(1))
    C = densify(A.crease, 50)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(C, axis=0), axis=1))])
    _, k = cKDTree(C).query(A.vertices)
    keep = (s[k] > 5.0) & (s[k] < s[-1] - 5.0)
    new = np.full(len(keep), -1)
    new[keep] = np.arange(int(keep.sum()))
    F = new[A.faces[np.all(keep[A.faces], axis=1)]]
    path = tmp_path / "cut.ply"
    trimesh.Trimesh(A.vertices[keep], F, process=False).export(path)
    code = main([str(path), "--N", "5", "--w-mm", "14.3", "--l-mm", "30", "--json", "--quiet"])
    r = json.loads(capsys.readouterr().out)
    assert code == 3
    assert "covers" in r["error"]


def test_analyze_scan_of_a_simulated_state_meets_the_issue_targets(state, tmp_path, capsys):
    """Seed 1: R within 2% and every crease point within 0.3 mm (issue 6).  Measured: max
    0.39 mm before the robust out-of-plane smoothing of the crease (scan.crease.
    _robust_lateral), 0.18 mm after."""

    A, code, r = _analyze(state, tmp_path, capsys, 1)
    assert code == 0
    assert r["R_mm"] == pytest.approx(A.R, rel=0.02)
    assert crease_distances(A, r).max() < 0.3


@pytest.mark.xfail(strict=True, reason="issue 6 open: on scans of simulated states a few crease points next to "
                   "the junctions and the sheet's ends still stray beyond 0.3 mm (benchmarks/results/scan_crease.md, "
                   "2026-12-14, sixteenth session's environment: within 0.3 mm on 8/10 scans of this state, worst "
                   "0.41 mm; 7/10 of the N=7 w=10 state, worst 0.35 mm; 4/9 of the N=9 l=40 w=12 state, worst "
                   "1.50 mm; 0/10 of N=11 l=30 w=10, worst 1.41 mm; 50 of 83 analysed scans over nine states, "
                   "eighteenth session; 51 of 84 after the junctions' failed sections were bridged, twenty-first; "
                   "held-out random scans, benchmarks/results/scan_heldout.md: see there)")
def test_every_scan_of_a_simulated_state_meets_the_crease_target(state, tmp_path, capsys):

    worst = 0.0
    for seed in range(1, 11):
        A, code, r = _analyze(state, tmp_path, capsys, seed)
        if code == 0:
            worst = max(worst, crease_distances(A, r).max())
    assert worst < 0.3


@pytest.fixture(scope="module")
def long_state():
    """The simulated N=9 l=100 w=14.3 state (regime II, l/w = 7): its end faces turn by
    24-26 deg at the first and last junctions (the faces between by 3-14 deg)."""
    sim = truth_state(Pattern.from_mm_deg(9, 100.0, 14.3, psi0_deg=90.0), "medium", h_mm=14.3 / 1.5)
    assert sim is not None
    return sim


def _analyze_long(long_state, tmp_path, capsys, seed):
    return analyze_state(long_state, 9, 14.3, 100.0, tmp_path, capsys, seed)


@pytest.mark.parametrize("seed", [1, 3])
def test_long_faced_state_is_traced_into_its_end_faces(long_state, tmp_path, capsys, seed):
    """Before the crease's continuation took its direction from a line over the last
    support (instead of two points a section step apart), kept its points past a failed
    section, and dropped apexes pulled onto a transverse crease, the crease stopped at the
    first junction: seed 1 printed R 7.5% high (81% of (N+1) w traced), seed 3 either
    hooked onto the end face or was refused.  Measured now: R +0.03% and +0.35%, the
    crease 99.6% and 99.3% of (N+1) w."""
    A, code, r = _analyze_long(long_state, tmp_path, capsys, seed)
    assert code == 0, r.get("error")
    assert r["R_mm"] == pytest.approx(A.R, rel=0.02)
    P = np.asarray(r["crease_points"])
    assert np.linalg.norm(np.diff(P, axis=0), axis=1).sum() > 0.98 * 10 * 14.3

    d = crease_distances(A, r)
    assert np.median(d) < 0.15
    assert d.max() < 1.0


@pytest.mark.parametrize("guard", [True, False])
def test_a_head_that_turns_onto_a_facet_ridge_is_not_taken(tmp_path, capsys, monkeypatch, guard):
    """Seed 3 of the long state as the simulator reached it until 2026-12-14 (stored_state;
    R 81.99 mm): without the two-support turn limit the crease's head follows a sharp facet
    ridge of the end face from the first junction (each one-support chord turning by 22-25
    deg, 50 deg over two supports; points up to 13.7 mm off, R 4.3% high) and passes every
    other check; with it the next candidate is taken.  (On the state the fixed saddle search
    reaches, R 84.88 mm, no seed of 1-20 meets that ridge: the limit changes nothing there;
    docs/scan_accuracy.md, "The saddle search fixed: the states move".)"""
    import scan.crease

    if not guard:
        monkeypatch.setattr(scan.crease, "MAX_FINISHED_TURN2_DEG", np.inf)
    A, code, r = _analyze_long(stored_state("N9_l100_w14.3_2026-12-13"), tmp_path, capsys, 3)
    assert code == 0, r.get("error")
    if guard:
        assert r["R_mm"] == pytest.approx(A.R, rel=0.02)
        assert crease_distances(A, r).max() < 1.0
    else:
        assert abs(r["R_mm"] / A.R - 1) > 0.03


def test_free_edge_tips_found_off_their_creases_do_not_decide_buckling(long_state, tmp_path, capsys):
    """Seed 2 of the long state (regime II, its own free-edge numbers 0.0035 and 0.0018):
    with l = 100 mm from a crease curved to R = 82 mm the tips were found 1-34 mm from the
    true ones, neighbouring tips 0.29-3.0 w apart instead of ~w, and one flank read 0.039 >
    0.02: regime III, wrong.  A flank whose neighbouring tips are not alike apart (largest
    over smallest > 1.35, or one < 0.6 w) is not measured (scans of regime I states and of
    buckled idealised edges: 0.85-1.05 w)."""
    A, code, r = _analyze_long(long_state, tmp_path, capsys, 2)
    assert code == 0
    ev = r["regime_evidence"]
    assert r["regime"] != "III"
    assert ev["edge_out_of_plane"] == [None, None]
    from scan.regime import MIN_TIP_CHORD, TIP_CHORD_SPREAD

    for lo, hi in ev["tip_chord_over_w"]:
        assert lo < MIN_TIP_CHORD or hi > TIP_CHORD_SPREAD * lo


@pytest.fixture(scope="module")
def bent_face_state():
    """The simulated N=7 l=50 w=12 Psi0=110 state (regime II) as reached until 2026-12-14
    (stored_state; the seeds below were chosen on it): its faces bend away from the crease,
    steep next to it and flatter 3-5 mm out.  The fixed saddle search reaches a nearby state
    (R 69.965 against 69.968 mm) on which seeds 21-35 give R within +0.8% where analysed
    but 4 of 15 are refused at the ends (docs/scan_accuracy.md)."""
    return stored_state("N7_l50_w12_psi110_2026-12-13")


@pytest.mark.parametrize("seed", [21, 23, 28])
def test_faces_that_bend_away_from_the_crease_do_not_bias_R(bent_face_state, tmp_path, capsys, seed):
    """Where the cross-section's wide flank lines met at the right lateral position but
    above the apex, their apex was taken (only the lateral position was compared with the
    hinge fit next to the apex): R +1.8, +2.4, +2.5% on these seeds (all eight seeds
    21-28: +0.9 to +2.5%).  Measured with the height compared too: +0.19, +0.11, +0.04%
    (seeds 21-28: -0.05 to +0.71%); crease median 0.06-0.08 mm and max 0.16-0.46 mm on
    seeds 21-28, against 0.06-0.15 and 0.60-1.38 mm before."""

    A, code, r = analyze_state(bent_face_state, 7, 12.0, 50.0, tmp_path, capsys, seed)
    assert code == 0, r.get("error")
    assert r["R_mm"] == pytest.approx(A.R, rel=0.01)
    d = crease_distances(A, r)
    assert np.median(d) < 0.12
    assert d.max() < 0.6


@pytest.fixture(scope="module")
def narrow_state():
    # faces 8 mm wide: at the default filter scale 10 the APSS support (6.4 mm at 0.6 mm
    # spacing) is 0.81 w and the faces are smoothed into the crease
    sim = truth_state(Pattern.from_mm_deg(13, 40.0, 8.0, psi0_deg=100.0), "medium", h_mm=8.0 / 1.5)
    assert sim is not None
    return sim


@pytest.mark.parametrize("seed", [1, 5])
def test_narrow_faces_are_traced_at_a_smaller_support(narrow_state, tmp_path, capsys, monkeypatch, seed):
    """Measured 2026-12-13 (benchmarks/results/scan_crease.md): 8-9 of 10 such scans were
    refused ("no sharp ridge") at the default filter scale; traced again at 0.55 w they are
    all analysed, R within 0.5%.  The curvature map keeps the requested support; the JSON
    says which support traced the crease.  Without the retry the same scan is refused."""
    import scan.cli as cli

    s = narrow_state
    A = scan_of_state(s.vertices, s.faces, s.rest_vertices, s.crease, 13, 8.0, 40.0,
                      spacing=0.6, noise=0.1, rng=np.random.default_rng(seed))
    path = tmp_path / "narrow.ply"
    trimesh.Trimesh(A.vertices, A.faces, process=False).export(path)
    argv = [str(path), "--N", "13", "--w-mm", "8", "--l-mm", "40", "--json", "--quiet"]
    code = main(argv)
    d = json.loads(capsys.readouterr().out)
    assert code == 0, d.get("error")
    assert d["crease_support_mm"] == pytest.approx(cli.RETRY_SUPPORT_FRACTIONS[0] * 8.0)
    assert d["curvature"]["filter_scale"] == 10.0 and d["curvature"]["support_mm"] > 0.75 * 8.0
    assert any("traced on an APSS map of support 4.4 mm" in w for w in d["warnings"])
    assert d["R_mm"] == pytest.approx(A.R, rel=0.02)
    monkeypatch.setattr(cli, "RETRY_SUPPORT_FRACTIONS", ())
    assert main(argv) == 3
    err = json.loads(capsys.readouterr().out)["error"]
    assert "try --filter-scale 6.2" in err


def test_a_half_transverse_crease_is_never_measured_as_the_central_one(tmp_path, capsys):
    """The simulated N=5 l=70 w=10 Psi0=90 state (regime II, faces 7 w long; stored, made
    2026-12-14 with the code of 95c16fb by `truth_state(..., "medium", h_mm=w / 1.5)`), scanned
    as `benchmarks/scan_regime.py` does (0.6 mm grid, 0.1 mm noise), seeds 1-3.  Before the
    crease's ends were checked against the sheet's edge, seed 2 printed R = 209 mm for 51 mm
    (exit 0): it had followed the first transverse crease from the free edge to the central one
    (70 mm, within 25% of (N+1) w = 60 mm, with 3 of 5 junction folds where facet ridges cross
    it).  Now a wrong crease is refused or another is found, whatever is measured is within 2%,
    and at least one scan is measured (seed 1: R +1.4%)."""
    S = stored_state("N5_l70_w10_psi90_2026-12-14")
    measured = 0
    for seed in (1, 2, 3):
        A, code, r = analyze_state(S, 5, 10.0, 70.0, tmp_path, capsys, seed)
        assert code in (0, 3)
        if code == 3:
            continue
        measured += 1
        assert r["R_mm"] == pytest.approx(A.R, rel=0.02)
        assert np.median(crease_distances(A, r)) < 0.3
        assert max(r["crease_end_to_edge_mm"]) < 2.0
    assert measured >= 1


HELDOUT13 = "heldout13_N9_l23.17_w17.56_psi94.7_2026-12-15"


def test_failed_sections_before_a_junction_are_bridged(tmp_path, capsys, monkeypatch):
    """Held-out simulated state 13 of ``benchmarks/scan_heldout.py`` (N=9 l=23.17 w=17.56
    Psi0=94.7, stored with the code of 2026-12-15 by its ``truth_state(..., "medium",
    h_mm=w / 1.5)``, with its scan 0's spacing and noise), scanned as that benchmark does
    (rng 1300): the re-sections 1-3 mm before the first junction fail (the junction's second
    fold) where the continued trace runs 0.6 mm off the crease.  Kept, those trace points put
    the crease 0.374 mm off there; dropped and bridged by their neighbours
    (``scan.crease._drop_bridged``), every point is within 0.3 mm (0.235 mm measured), at
    least 0.08 mm better than with them kept, and R within 0.2% either way."""
    import scan.crease as sc

    z = np.load(DATA / f"state_{HELDOUT13}.npz")
    S = stored_state(HELDOUT13)
    N, w, l = int(z["N"]), float(z["w"]), float(z["l"])
    A = scan_of_state(S.vertices, S.faces, S.rest_vertices, S.crease, N, w, l, spacing=float(z["spacing"]),
                      noise=float(z["noise"]), rng=np.random.default_rng(1300))
    path = tmp_path / "state_scan.ply"
    trimesh.Trimesh(A.vertices, A.faces, process=False).export(path)
    worst = {}
    for bridged in (True, False):
        if not bridged:
            monkeypatch.setattr(sc, "_drop_bridged", lambda tr, pts, ok, rho: np.where(ok[:, None], pts, tr))
        code = main([str(path), "--N", str(N), "--w-mm", f"{w:g}", "--l-mm", f"{l:g}", "--json", "--quiet"])
        r = json.loads(capsys.readouterr().out)
        assert code == 0
        assert r["R_mm"] == pytest.approx(A.R, rel=0.002)
        worst[bridged] = crease_distances(A, r).max()
    assert worst[True] < 0.3
    assert worst[True] < worst[False] - 0.08
