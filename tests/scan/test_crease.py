"""Crease extraction on generated accordion scans (truth known)."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from accordion.measure import measure_crease
from scan.apss import apss_curvature
from scan.crease import extract_crease
from scan.io import RawScan, clean_scan
from scan.surfaces import cylinder
from scan.synthetic import accordion_scan
from scan.trust import trusted_mask


def _extract(V, F, **kw):
    c = clean_scan(RawScan(V, F))
    curv = apss_curvature(c.vertices, c.normals, filter_scale=10)
    t = trusted_mask(c.vertices, c.faces, curv)
    return extract_crease(c.vertices, curv.mean, curv.normal, curv.support, trusted=t, **kw)


@pytest.mark.parametrize("seed, kw", [
    (1, {}),
    (2, {"R": 45.0, "spacing": 0.5, "flank_deg": 40.0}),
    (3, {"noise": 0.05, "N": 13, "w": 8.0, "l": 25.0, "R": 80.0}),
])
def test_generated_accordion(seed, kw):
    A = accordion_scan(rng=np.random.default_rng(seed), **kw)
    tr = _extract(A.vertices, A.faces, expected_length=(A.N + 1) * A.w)
    assert tr, tr.message
    d = cKDTree(A.crease).query(tr.points)[0]
    assert d.max() < 0.3  # issue 6: crease polyline within 0.3 mm
    m = measure_crease(tr.points, N=A.N, w=A.w, towards=-tr.up)
    assert abs(m.R / A.R - 1) < 0.02  # issue 6: R within 2%
    assert m.curvature > 0  # arch standing on its free edges
    length = np.linalg.norm(np.diff(tr.points, axis=0), axis=1).sum()
    assert length > 0.9 * (A.N + 1) * A.w
    assert abs(tr.fold_deg - 2 * kw.get("flank_deg", 30.0)) < 8


def test_smooth_surface_is_refused():
    S = cylinder(R=30.0, n=20000)
    tr = _extract(S.vertices, S.faces)
    assert not tr
    assert "ridge" in tr.message or "fold" in tr.message


@pytest.mark.parametrize("seed", [0, 1])
def test_polygonal_crease_vertices_and_eq1(seed):
    """Crease made of N+1 straight faces (vertices on the circle of radius R): the measured
    turning angles and Eq. 1 against the polygon's own (measured on seeds 0-2: angles within
    2.3 deg, median 0.3 deg; kappa within 3%)."""
    A = accordion_scan(polygonal=True, rng=np.random.default_rng(seed))
    truth = measure_crease(A.crease, N=A.N, w=A.w)
    tr = _extract(A.vertices, A.faces, expected_length=(A.N + 1) * A.w)
    assert tr, tr.message
    m = measure_crease(tr.points, N=A.N, w=A.w, towards=-tr.up)
    assert abs(m.R / truth.R - 1) < 0.02
    err = np.degrees(np.abs(m.turning_angles - truth.turning_angles))
    assert len(err) == A.N and np.median(err) < 1.0 and err.max() < 3.5
    assert abs(m.kappa_discrete / truth.kappa_discrete - 1) < 0.05
    assert cKDTree(A.crease).query(tr.points)[0].max() < 0.3


@pytest.mark.parametrize("tie_rel, stable", [(None, True), (0.0, False)])
def test_arc_trace_does_not_hang_on_rounding_of_the_weights(monkeypatch, tie_rel, stable):
    """Triples from one arc give the same inlier run, whose score then ties to rounding; a
    1e-14 change of the weights must not change the trace (ties go to the best-fitting
    circle).  With the tie band off (the behaviour before 2026-12-12) it does."""
    import scan.crease as sc

    if tie_rel is not None:
        monkeypatch.setattr(sc, "TIE_REL", tie_rel)
    rng = np.random.default_rng(3)
    R, rho = 80.0, 3.0
    t = rng.uniform(-0.45, 0.45, 1500)
    C = np.column_stack([R * np.sin(t), R * (1 - np.cos(t)), np.zeros_like(t)])
    C += rng.normal(scale=0.25, size=C.shape)
    W = rng.uniform(0.5, 1.5, len(C))
    changed = 0
    for k in range(6):
        W2 = W * (1.0 + 1e-14 * np.random.default_rng(100 + k).standard_normal(len(W)))
        a = sc._arc_trace(C, W, rho, 72.0, np.random.default_rng(k))
        b = sc._arc_trace(C, W2, rho, 72.0, np.random.default_rng(k))
        changed += a.shape != b.shape or not np.allclose(a, b, atol=1e-9)
    assert (changed == 0) == stable


def test_short_crease_is_accepted_when_the_pattern_says_so():
    """(N+1) w = 60 mm is 9 supports at filter scale 10 and 0.6 mm spacing: without the
    pattern a ridge that short is refused (it need not run the sheet's length); with it the
    whole crease is measured (measured on seeds 1, 2: R within 0.5%, points within 0.26 mm)."""
    A = accordion_scan(N=5, w=10.0, l=20.0, spacing=0.6, rng=np.random.default_rng(1))
    tr = _extract(A.vertices, A.faces, expected_length=(A.N + 1) * A.w)
    assert tr, tr.message
    m = measure_crease(tr.points, N=A.N, w=A.w, towards=-tr.up)
    assert abs(m.R / A.R - 1) < 0.02
    assert cKDTree(A.crease).query(tr.points)[0].max() < 0.3
    tr = _extract(A.vertices, A.faces)
    assert not tr and "only" in tr.message


def _analyse_long(tmp_path, capsys, seed):
    """analyze-scan (with the pattern) on the idealised N=5 l=70 w=10 scan of ``seed``:
    (exit code, JSON result or None, the scan)."""
    import json

    import trimesh

    from scan.cli import main

    A = accordion_scan(N=5, w=10.0, l=70.0, spacing=0.6, rng=np.random.default_rng(seed))
    path = tmp_path / "long.ply"
    trimesh.Trimesh(A.vertices, A.faces, process=False).export(path)
    code = main([str(path), "--N", "5", "--w-mm", "10", "--l-mm", "70", "--json", "--quiet"])
    out = capsys.readouterr().out
    return code, (json.loads(out) if code == 0 else None), A


def _assert_on_the_crease(d, A):
    assert abs(d["R_mm"] / A.R - 1) < 0.02
    dist = cKDTree(A.crease).query(np.asarray(d["crease_points"]))[0]
    assert np.median(dist) < 0.1 and dist.max() < 0.5


@pytest.mark.parametrize("fractions, found", [(None, True), ((0.5,), False)])
def test_long_faces_central_crease_below_the_transverse_folds(monkeypatch, tmp_path, capsys, fractions, found):
    """l = 7 w: the transverse folds are sharper than the central crease (|H| 99.5th percentile
    0.39 against 0.165 /mm on it), which then has no ridge candidates at half the peak; with
    the pattern known, lower candidate thresholds are tried until a crease crosses the
    junctions (scan.cli's validate).  Before (fractions = (0.5,)) the scan was refused."""
    import scan.crease as sc

    if fractions is not None:
        monkeypatch.setattr(sc, "CANDIDATE_FRACTIONS", fractions)
    code, d, A = _analyse_long(tmp_path, capsys, 1)
    assert (code == 0) == found
    if found:
        assert abs(d["R_mm"] / A.R - 1) < 0.02
        assert d["regime_evidence"]["n_junction_folds"] >= 0.5 * A.N


@pytest.mark.parametrize("old_ranking", [False, True])
def test_long_faces_raw_traces_ranked_by_the_trusted_length(monkeypatch, tmp_path, capsys, old_ranking):
    """A raw trace runs on trusted vertices, a support or more inside the sheet's ends, so the
    central crease shows (N+1) w - 2 supports of it (here 42 of 60 mm).  Ranked against
    (N+1) w, 59-60 mm stretches of the 140 mm transverse creases came first and the central
    crease 13th of 16, beyond the traces refined: the scan was refused.  (The extra traces'
    order by crossings, which also finds it, is switched off here.)"""
    import scan.crease as sc

    monkeypatch.setattr(sc, "_crossings", lambda tr, others, rho: 0)
    if old_ranking:
        monkeypatch.setattr(sc._Surface, "raw_score", sc._Surface.score)
    code, d, A = _analyse_long(tmp_path, capsys, 401)
    assert (code == 0) == (not old_ranking)
    if not old_ranking:
        _assert_on_the_crease(d, A)


def test_crossings_counts_distinct_places_where_other_traces_cross():
    from scan.crease import _crossings

    line = np.column_stack([np.linspace(0, 60, 121), np.zeros(121), np.zeros(121)])
    across = [np.column_stack([np.full(41, x), np.linspace(-20, 20, 41), np.zeros(41)]) for x in (10, 30, 50)]
    parallel = line + [0.0, 1.0, 0.0]  # a duplicate of the same ridge: does not cross
    far = across[0] + [0.0, 0.0, 10.0]  # passes beyond half a support
    assert _crossings(line, [line, parallel, far, *across], rho=6.0) == 3
    near = across[1] + [3.0, 0.0, 0.0]  # 3 mm from the crossing at 30: the same place
    assert _crossings(line, [across[1], near], rho=6.0) == 1
    assert _crossings(across[0], [line, parallel], rho=6.0) == 1  # a transverse crease: one crossing


@pytest.mark.parametrize("by_crossings", [True, False])
def test_long_faces_extra_traces_refined_by_crossings_first(monkeypatch, tmp_path, capsys, by_crossings):
    """When no first candidate validates, the other raw traces are refined in order of how
    many ridges cross them: on this N=5 l=70 scan the central crease is broken by a hole
    into 31 mm traces that rank below 40-46 mm stretches of transverse creases by length,
    beyond the refinement budget (refused before)."""
    import scan.crease as sc

    if not by_crossings:
        monkeypatch.setattr(sc, "_crossings", lambda tr, others, rho: 0)
    code, d, A = _analyse_long(tmp_path, capsys, 404)
    assert (code == 0) == by_crossings
    if by_crossings:
        _assert_on_the_crease(d, A)


def test_finished_turn_limit_passes_an_accordion_and_catches_a_hooked_end():
    """The central crease turns by w / R at each junction (10 deg for w = 14.3 at R = 82 mm)
    and a simulated end face by up to ~25 deg at the last junction; a head that hooked
    onto another ridge (measured on a simulated state: 37 deg over one support) is refused;
    over two supports (MAX_FINISHED_TURN2_DEG) this polyline turns by 35 deg (the end
    face's 25 plus a junction's 10), the creases found on scans of a simulated N=9 l=100
    state by 28-31, a head that turned onto a facet ridge of the end face by 50."""
    from scan.crease import MAX_FINISHED_TURN2_DEG, MAX_FINISHED_TURN_DEG, _max_turn_deg

    R, w, n = 82.0, 14.3, 10
    ang = np.arange(n) * w / R  # the n faces' directions
    ang[-1] += np.radians(25.0)  # the end face turned by 25 deg more at the last junction
    V = np.column_stack([np.cumsum(np.r_[0.0, w * np.cos(ang)]), np.cumsum(np.r_[0.0, w * np.sin(ang)]),
                         np.zeros(n + 1)])
    from accordion.polyline import densify

    crease = densify(V, 40)
    rho = 6.1  # the support of those scans, mm
    assert _max_turn_deg(crease, rho) < MAX_FINISHED_TURN_DEG
    t = crease[1] - crease[0]
    t /= np.linalg.norm(t)
    side = np.array([-t[1], t[0], 0.0])
    hook = crease[0] - 3.0 * t + 7.5 * side  # the first points up to 7.5 mm off to the side
    hooked = np.vstack([hook + (crease[0] - hook) * np.linspace(0, 1, 12)[:-1, None], crease])
    assert _max_turn_deg(hooked, rho) > MAX_FINISHED_TURN_DEG
    # over two supports: the end face's 25 deg plus the arc passes; a head turning by 45
    # deg at the first junction (a facet ridge of the end face) does not
    assert _max_turn_deg(crease, rho, skip=1) < MAX_FINISHED_TURN2_DEG
    a = ang[1] - np.radians(45.0)  # the head's direction, 45 deg off the next face's
    H = V[1] - w * np.array([np.cos(a), np.sin(a), 0.0])
    turned = densify(np.vstack([H, V[1:]]), 40)
    assert _max_turn_deg(turned, rho, skip=1) > MAX_FINISHED_TURN2_DEG


def test_trim_ends_drops_apexes_pulled_off_the_crease_and_keeps_a_turning_end():
    """A refined crease whose last two apexes sat on a transverse crease, 5 and 7 mm off
    (measured at a junction of a simulated N=9 l=100 scan): both dropped, nothing else; an
    end face that turns by 25 deg a third of a support before the end is kept whole."""
    from scan.crease import _trim_ends

    rho, step = 6.5, 1.0
    s = np.arange(0.0, 60.0 + step / 2, step)
    line = np.column_stack([s, 0.02 * np.sin(s), np.zeros_like(s)])  # straight, small scatter
    pulled = line.copy()
    pulled[0, 1] += 7.0
    pulled[1, 1] += 5.0
    out = _trim_ends(pulled, rho)
    assert len(out) == len(line) - 2
    assert np.array_equal(out, line[2:])
    kink = 0.33 * rho  # the end face begins here, turned by 25 deg
    a = np.radians(25.0)
    bent = line.copy()
    head = s < kink
    bent[head, 0] = kink - (kink - s[head]) * np.cos(a)
    bent[head, 1] = (kink - s[head]) * np.sin(a)
    assert np.array_equal(_trim_ends(bent, rho), bent)


def test_short_runs_of_failed_sections_are_bridged_and_long_ones_keep_the_trace():
    """Re-sectioning a continued crease (scan.crease._drop_bridged): a run of failed sections
    whose successful neighbours lie at most MAX_BRIDGED_GAP supports apart, with two successes
    either side, and at least half of whose sections found an apex that failed the
    flank-fit test (a junction's second fold), is dropped, so that the neighbours bridge it,
    instead of keeping the trace's points, which can run 0.6 mm off the crease there
    (held-out simulated state 13, scan 0, before its first junction).  Kept: a run whose
    sections found no apex (a hole on the crease: a chord across it biases R on a strongly
    curved crease, held-out idealised seed 47), a longer run, a run split by a single
    success (either half short enough, but one success on one side), a run within END_KEEP
    supports of either end, and the failures at either end (the continuation onto an end
    face).  Every kept run here would be dropped without the condition that keeps it."""
    from scan.crease import END_KEEP, MAX_BRIDGED_GAP, _drop_bridged

    rho, step = 4.0, 0.5
    s = np.arange(0.0, 120.0 + step / 2, step)
    truth = np.column_stack([s, 0.002 * (s - 60.0) ** 2, np.zeros_like(s)])
    trace = truth + [0.0, 0.0, 0.6]
    apexes = truth.copy()
    ok = np.ones(len(s), bool)
    gap = 0.8 * MAX_BRIDGED_GAP * rho
    pulled = [0.0, 1.0, 0.0]  # found, pulled off the crease, failed

    def run(lo, hi, found=True):
        m = (s > lo) & (s < hi)
        ok[m] = False
        if found:
            apexes[m] += pulled
        else:
            apexes[m] = np.nan
        return m

    start = run(-1.0, 1.2)  # the first sections: no success before them
    near_start = run(0.9 * END_KEEP * rho - 1.0, 0.9 * END_KEEP * rho)
    junction = run(20.0, 20.0 + gap)
    hole = run(30.0, 30.0 + gap, found=False)
    longer = run(40.0, 40.0 + 1.3 * MAX_BRIDGED_GAP * rho)
    split = run(60.0, 60.0 + 1.6 * MAX_BRIDGED_GAP * rho)
    lone = np.flatnonzero(split)[len(np.flatnonzero(split)) // 2]
    ok[lone] = True
    apexes[lone] = truth[lone]
    near_end = run(120.0 - 0.9 * END_KEEP * rho - 1.0, 120.0 - 0.9 * END_KEEP * rho)
    end = run(119.0, 121.0)
    assert start[0] and end[-1] and all(m.sum() >= 2 for m in (near_start, junction, hole, longer, split, near_end))
    out = _drop_bridged(trace, apexes, ok, rho)
    kept = ~junction
    assert len(out) == kept.sum()
    assert np.array_equal(out, np.where(ok[:, None], truth, trace)[kept])


def _section_at_origin(P):
    """scan.crease._cross_section of the points P at (0, 0.2, 0.3), across x, up z (support
    6.6 mm, spacing 0.6 mm): (apex or None, bend, flank rms, hinge rms)."""
    from scan.crease import _cross_section

    return _cross_section(P, cKDTree(P), np.array([0.0, 0.2, 0.3]), np.array([1.0, 0, 0]),
                          np.array([0.0, 0, 1.0]), 6.6, 0.6)


def _ridge_slab(profile, noise, seed):
    """Points of a straight ridge along x (apex on the x axis, height z = profile(|y|)),
    0.6 mm grid over x in [-3, 3], y in [-10, 10], isotropic noise (mm)."""
    rng = np.random.default_rng(seed)
    x, y = np.meshgrid(np.arange(-3.0, 3.01, 0.6), np.arange(-10.0, 10.01, 0.3), indexing="ij")
    P = np.column_stack([x.ravel(), y.ravel(), profile(np.abs(y.ravel()))])
    return P + rng.normal(0.0, noise, P.shape)


@pytest.mark.parametrize("seed", range(5))
def test_cross_section_apex_where_the_faces_bend_away_from_the_crease(seed):
    """A symmetric fold whose flanks flatten 3 mm from the crease (slope 1, then 0.5: the
    faces of a regime II state bend so, simulated N=7 l=50 w=12): the wide flank lines
    meet 1.5 mm below the apex, at the right lateral position.  The hinge fit next to the
    apex must win: before the apex's height was compared too, noise 0.1 mm made the lateral
    agreement pass and the wide apex was returned on seeds 2 and 4 (1.09 and 1.03 mm low),
    which read R 2.5% off on scans of that state.  Measured now: at most 0.16 mm low."""
    P = _ridge_slab(lambda u: -np.where(u < 3.0, u, 3.0 + 0.5 * (u - 3.0)), 0.1, seed)
    apex, bend, _, _ = _section_at_origin(P)
    assert apex is not None and bend > 45.0  # a fold (the wide lines: 59-62 deg)
    assert abs(apex[2]) < 0.3 and abs(apex[1]) < 0.3


@pytest.mark.parametrize("seed", range(5))
def test_cross_section_apex_of_a_straight_fold_uses_the_whole_flanks(seed):
    """Straight flanks: the wide fits agree with the hinge fit in both coordinates and,
    using every point, are the more precise (measured: within 0.063 mm in height and
    0.042 mm across, seeds 0-4; unchanged by the height comparison)."""
    P = _ridge_slab(lambda u: -u, 0.1, seed)
    apex, _, _, _ = _section_at_origin(P)
    assert abs(apex[2]) < 0.1 and abs(apex[1]) < 0.1


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("flank_deg, tol", [(65.0, 0.15), (70.0, 0.4)])
def test_cross_section_apex_of_a_sharp_fold(seed, flank_deg, tol):
    """Flanks 65 and 70 deg below the horizontal (folds of 130 and 140 deg; a simulated
    state's central crease folded by 127 deg on its end face): across the fold each flank
    spans only cos 65 = 0.42 (0.34) of its length, and the flank-extent test, taken across,
    found no apex on seeds 0, 2 and 4 at 65 deg and on none at 70 (noise 0.1 mm).  Measured
    with the distances from the section's centre: every seed within 0.13 mm at 65 deg and
    0.35 mm at 70 (the steeper the flank, the more the noise moves the apex across)."""
    P = _ridge_slab(lambda u: -np.tan(np.radians(flank_deg)) * u, 0.1, seed)
    apex, bend, _, _ = _section_at_origin(P)
    assert apex is not None and abs(bend - (180.0 - 2.0 * (90.0 - flank_deg))) < 10.0
    assert abs(apex[1]) < tol and abs(apex[2]) < tol


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("depth", [3.0, 5.0])
def test_cross_section_of_a_cut_flank_with_one_outlier_gives_no_apex(seed, depth):
    """A 40 deg fold (flanks 20 deg below the horizontal) whose one flank is cut 2.5 mm from
    the apex: too short for a flank (under 0.4 supports along it), no apex.  One outlier
    spike 3 or 5 mm below that flank must not make it long enough: with the extent taken
    over every flank point's distance from the section's centre, before the line fit's
    trimming, the section was accepted on every seed (apex 0.04-0.21 mm across, bend
    27-55 deg; the review's case).  The extent is now that of the points the fit kept,
    along the fitted line."""
    slope = np.tan(np.radians(20.0))
    P = _ridge_slab(lambda u: -slope * u, 0.05, seed)
    P = P[P[:, 1] < 2.5]
    assert _section_at_origin(P)[0] is None
    P = np.vstack([P, [[0.0, 2.0, -2.0 * slope - depth]]])
    assert _section_at_origin(P)[0] is None


@pytest.mark.parametrize("seed", [2, 3])
def test_sharp_central_fold_is_traced_end_to_end(tmp_path, capsys, seed):
    """analyze-scan on an idealised N=5 w=12 l=30 accordion whose flanks are 66 deg below
    the ridge (spacing 0.5 mm, noise 0.05 mm, holes, outliers, random pose): refused before
    the flank extent was measured along the flanks (the longest crease found 27.5 / 38.7 mm
    of (N+1) w = 72 mm: most of its sections found no flank wide enough); now R within 0.5%
    and every crease point within 0.3 mm (measured: +0.43 / -0.32%, 0.20 / 0.21 mm)."""
    import json

    import trimesh

    from scan.cli import main

    A = accordion_scan(R=70.0, N=5, w=12.0, l=30.0, spacing=0.5, noise=0.05, flank_deg=66.0, pleat=0.15,
                       rng=np.random.default_rng(seed))
    path = tmp_path / "sharp.ply"
    trimesh.Trimesh(A.vertices, A.faces, process=False).export(path)
    code = main([str(path), "--N", "5", "--w-mm", "12", "--l-mm", "30", "--json", "--quiet"])
    d = json.loads(capsys.readouterr().out)
    assert code == 0, d.get("error")
    assert abs(d["R_mm"] / A.R - 1) < 0.005
    assert cKDTree(A.crease).query(np.asarray(d["crease_points"]))[0].max() < 0.3


@pytest.mark.parametrize("centre_y, has_apex", [(0.0, False), (7.0, True)])
def test_cross_section_through_a_hole_at_the_apex_gives_no_apex(centre_y, has_apex):
    """A hole of radius 2.5 mm on the ridge leaves the slab no points near the apex; the
    hinge fit then found a false apex on the hole's rim (on a simulated N=7 l=25 w=10
    scan a run of such apexes up to 2.7 mm off passed the despiking).  The section gives
    no apex there; a hole on a flank leaves the apex as it was."""
    P = _ridge_slab(lambda u: -u, 0.05, 0)
    P = P[np.hypot(P[:, 0], P[:, 1] - centre_y) > 2.5]
    apex, _, _, _ = _section_at_origin(P)
    assert (apex is not None) == has_apex
    if has_apex:
        assert abs(apex[2]) < 0.1 and abs(apex[1]) < 0.1
