"""``analyze-scan MESH``: APSS curvature map, central crease, R and Eq. 1 of a 3D scan.

MESH is a PLY (ascii or binary), OBJ or STL mesh, or a PLY point cloud, in mm (several
partial scans: registered onto the first, FPFH + RANSAC then ICP, and fused).  The scan
is cleaned (NaN, duplicate vertices, degenerate faces, outliers, small pieces), its APSS
curvature computed as MeshLab's "Colorize curvature (APSS)" with the same filter scale,
the central crease extracted as the sharp mountain ridge along the sheet and measured as
the paper does (SVD plane, best-fit circle, vertices, Eq. 1).
"""

from __future__ import annotations

import argparse
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from accordion.cli import AnalysisError, InputError, add_pattern_args, make_parser, positive_float, run

__all__ = ["main"]

#: Bounding-box diagonals (mm) outside which the scan's length unit is questioned in a warning:
#: folded sheets are centimetres to a metre across.
PLAUSIBLE_SIZE_MM = (2.0, 5000.0)
log = logging.getLogger("creaselab.scan")


def _parser() -> argparse.ArgumentParser:
    p = make_parser("analyze-scan", __doc__.splitlines()[0].strip("`: "))
    p.add_argument("mesh", type=Path, nargs="+",
                   help="PLY, OBJ or STL mesh or PLY point cloud (mm); several partial scans are "
                        "registered onto the first and fused")
    p.add_argument("--filter-scale", type=positive_float, default=10.0, metavar="S",
                   help="APSS kernel scale in point spacings, as MeshLab's 'MLS - Filter scale' (10)")
    p.add_argument("--support-mm", type=positive_float, default=None, metavar="H",
                   help="fixed APSS support radius in mm instead of --filter-scale")
    p.add_argument("--eval-spacing", type=positive_float, default=0.25, metavar="F",
                   help="run APSS at one vertex per voxel of F supports and interpolate the rest (0.25)")
    p.add_argument("--every-vertex", action="store_true",
                   help="run APSS at every vertex, as MeshLab does (slower; by default it runs at one vertex "
                        "per --eval-spacing voxel and wherever the map is steep, and interpolates the rest: "
                        "within a few %% of p95 |H| on creased scans, docs/scan_accuracy.md)")
    p.add_argument("--curvature-only", action="store_true",
                   help="curvature map only, no crease (for surfaces that are not accordions)")
    add_pattern_args(p)
    return p


def _stats(H, trusted):
    use = trusted if trusted.any() else np.isfinite(H)
    if not use.any():
        return None, None
    return float(np.median(H[use])), float(np.percentile(np.abs(H[use]), 95))


#: Largest turning angle at one vertex of a trustworthy central crease, degrees: a turn of
#: 2 asin(w / 2R) = 60 deg means R = w, far beyond any accordion the paper made or
#: simulated; a path that turns onto a transverse crease turns by about 90 deg.
MAX_TURN_DEG = 60.0
#: With the pattern known, a crease traced only in part is refused when its untraced
#: ends could move R by more than this (estimated with this safety factor).
MAX_COVERAGE_BIAS = 0.015
COVERAGE_SAFETY = 1.5
#: ... and when either end face (junction to sheet end) is traced over less than this
#: fraction of w: half, so that no more of it is extrapolated than was measured.
MIN_END_FACE_TRACED = 0.5
#: With the pattern known, a refusal suggests a smaller support when it exceeds this
#: fraction of w.
SUPPORT_HINT_FRACTION = 0.6
#: ... and before refusing, traces the crease again on APSS maps of these supports (fractions
#: of w, in turn; the reported curvature map keeps the requested support).  Measured on
#: simulated N=13 l=40 w=8 scans (support 6.4 mm = 0.81 w at filter scale 10, 8 of 10 refused
#: there): 10 of 10 analysed at filter scales 7, 6 and 5 (0.56, 0.48, 0.40 w), R within 0.5%.
RETRY_SUPPORT_FRACTIONS = (0.55, 0.45)
#: The central crease shows a transverse fold at this fraction of its N junctions at least.
MIN_JUNCTION_FRACTION = 0.5
#: With the pattern known, a crease whose end lies farther than this fraction of w from
#: the sheet's edge is not the central crease (see :func:`_end_problem`).  Measured
#: (2026-12-14): the accepted creases of `benchmarks/scan_crease.py`'s 150 scans end within
#: 0.91 mm of the edge (0.11 w at most), those of the 187 analysed held-out scans within
#: 1.52 mm (`benchmarks/scan_heldout.py`); the transverse crease that a scan of the
#: simulated N=5 l=70 w=10 state had taken for the central one (R 4.1x the truth, exit 0)
#: ended 9.4 mm = 0.94 w inside.
MAX_END_TO_EDGE = 0.5


def _check_arc(d: dict, crease, w_mm) -> None:
    """Refuse a crease that is not an arc of the fitted circle (exit 3).

    The central crease of an accordion is N+1 straight pieces of length w on a circle, so
    it deviates from the fitted circle by at most the sagitta of one piece, w^2 / (8 R),
    plus the scatter of the crease points themselves (``crease_fit_rms_mm``).  A ridge
    that turns onto a transverse crease or a facet edge, or a buckled crease, deviates by
    far more; its R would be a wrong number, so none is printed.  Without w, one
    hundredth of the crease length stands in for the sagitta.
    """
    turns = [abs(a) for a in d.get("turning_angles_deg") or [] if a is not None and np.isfinite(a)]
    if turns and max(turns) > MAX_TURN_DEG:
        raise AnalysisError(
            f"the crease found turns by {max(turns):.0f} deg at one vertex (more than {MAX_TURN_DEG:g} deg, "
            "a radius below w): a transverse crease was probably followed"
        )
    rms, R = d.get("fit_rms_mm"), d.get("R_mm")
    if rms is None or not np.isfinite(rms):
        return
    pts = np.asarray(crease.points, float)
    length = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
    if w_mm is not None and R is not None and np.isfinite(R) and abs(R) > w_mm / 2:
        sag = abs(R) - np.sqrt(R * R - w_mm * w_mm / 4)
    else:
        sag = 0.01 * length
    allowed = 3.0 * float(crease.rms_mm if np.isfinite(crease.rms_mm) else 0.0) + sag
    if rms > allowed:
        raise AnalysisError(
            f"the crease found is not an arc: it deviates from its circle by {rms:.2g} mm rms, more than "
            f"{allowed:.2g} mm (one segment's sagitta plus 3x the point scatter); a transverse crease or a "
            "facet ridge was probably followed, or the sheet is buckled"
        )


def _check_coverage(crease, L, w, junctions, R, towards, corr):
    """Refuse a crease traced only in part when its missing ends would move R (exit 3).

    The paper's R is the best arc to the whole crease, and simulated and real creases
    curve more near their ends: on simulated states, leaving 4% of the crease out moves R
    by 0.3-2.3%, 14% by up to 10% (``docs/scan_accuracy.md``).  How much depends on the
    sheet, so it is measured on the crease found: R again with another 2% trimmed from
    each end gives dR per unit of missing length; with ``COVERAGE_SAFETY`` times that
    over the length missing the bias must stay below ``MAX_COVERAGE_BIAS``.

    That estimate holds only where the trimmed ends curve like the missing ones.  The end
    faces (from the first and last junctions, ``junctions``: their arc lengths along the
    crease, mm, :func:`scan.regime.measure_regime`) are not like the faces between
    junctions: their free ends let them curve more (simulated N = 9, l = 100 mm: the
    crease traced from the first junction to 2 mm past the last, 81% of (N+1) w, R 7.5%
    high while the trimmed crease moved R by 0.012% per %).  So each end face must be
    traced over at least as much of it as is missing (``MIN_END_FACE_TRACED`` of w), else
    the crease is refused.  Returns a warning (or None) when R is kept while more than 2%
    is missing."""
    from accordion.measure import measure_crease
    from accordion.polyline import arc_length, even_sampling

    pts = np.asarray(crease.points, float)
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    length = float(seg.sum())
    missing = 1.0 - length / L
    if missing <= 0.02 or not np.isfinite(R):
        return None
    sj = np.asarray(junctions, float)
    for name, traced in (("first", sj[0]), ("last", length - sj[-1])):
        if traced < MIN_END_FACE_TRACED * w:
            raise AnalysisError(
                f"the crease found covers {length:.1f} mm of (N+1) w = {L:.1f} mm ({100 * length / L:.0f}%) and "
                f"runs only {max(traced, 0.0):.1f} mm past the {name} junction, into an end face w = {w:g} mm "
                "long: how the end face curves is not measured, and it can move R by several %; if --N and "
                "--w-mm are right, try a smaller --filter-scale"
            )
    s = arc_length(pts)
    cut = 0.02 * L
    keep = (s >= cut) & (s <= length - cut)
    m = measure_crease(even_sampling(pts[keep]), N=None, w=None, towards=towards, correlation_length=corr)
    sens = abs(m.R / R - 1.0) / (2 * cut / L) if m and np.isfinite(m.R) else math.inf
    bias = COVERAGE_SAFETY * sens * missing
    if bias > MAX_COVERAGE_BIAS:
        raise AnalysisError(
            f"the crease found covers {length:.1f} mm of (N+1) w = {L:.1f} mm ({100 * length / L:.0f}%), and its "
            f"R moves by {sens:.2g}% per % of crease left out: the ends not traced could move R by "
            f"~{100 * bias:.2g}% (more than {100 * MAX_COVERAGE_BIAS:g}%); if --N and --w-mm are right, try a smaller "
            "--filter-scale"
        )
    return (f"the crease found covers {100 * length / L:.0f}% of (N+1) w; its R moves by {sens:.2g}% "
            f"per % left out, so the untraced ends are estimated to move R by < {100 * bias:.2g}%")


def _support_hint(support_mm, args) -> str:
    """A hint when the APSS support is most of a face width: the faces are then smoothed
    into the crease (simulated N=11 l=56 w=8 scans at filter scale 10, support 6.4 mm:
    4 of 5 had no ridge candidates; at filter scale 7 (4.5 mm) all 5 were analysed, R
    within 1.6%; at the suggested 6.2 (4.0 mm) 3, R within 1.4%, and 2 refused).  Empty
    otherwise."""
    if args.w_mm is None or support_mm <= SUPPORT_HINT_FRACTION * args.w_mm:
        return ""
    scale = "--support-mm" if args.support_mm is not None else "--filter-scale"
    now = args.support_mm if args.support_mm is not None else args.filter_scale
    return (f"the APSS support ({support_mm:.2g} mm) is {support_mm / args.w_mm:.2g} of w = {args.w_mm:g} mm, so "
            f"the faces are smoothed into the crease: try {scale} {now * 0.5 * args.w_mm / support_mm:.2g} "
            "(half of w); ")


def _tracing_map(scan, args, curv):
    """The APSS map the crease tracer and the trust mask read, and its trusted vertices.

    They read the map as measured when they were tuned (voxel representatives, interpolated
    elsewhere: scan.apss.Curvature.tracing); the refined map is the one reported and written.
    Fused scans: each part's open edges lie inside the other parts' surface, so mesh
    boundaries say nothing there; the point-cloud (centroid offset) criterion is used."""
    from .trust import trusted_mask

    tmap = curv.tracing if curv.tracing is not None else curv
    return tmap, trusted_mask(scan.vertices, scan.faces if len(args.mesh) == 1 else None, tmap)


def _trace_at_smaller_supports(scan, args, L, validate, first, support_mm, warnings):
    """The crease traced on APSS maps of RETRY_SUPPORT_FRACTIONS of w, when the requested
    support (most of a face width) found none; returns (trace, hint for a refusal, the support
    it was traced at, mm)."""
    from .apss import apss_curvature
    from .crease import extract_crease

    tried = []
    for frac in RETRY_SUPPORT_FRACTIONS:
        support = frac * args.w_mm
        log.info("no crease at the APSS support %.3g mm (%.2g w): tracing at %.3g mm", support_mm,
                 support_mm / args.w_mm, support)
        tried.append(f"{support:.2g}")
        try:
            curv = apss_curvature(scan.vertices, scan.normals, support=support,
                                  eval_spacing=None if args.every_vertex else args.eval_spacing)
        except ValueError as exc:  # e.g. too few points in so small a support
            log.info("  APSS at %.3g mm: %s", support, exc)
            continue
        tmap, trusted = _tracing_map(scan, args, curv)
        crease = extract_crease(scan.vertices, tmap.mean, tmap.normal, tmap.support, trusted=trusted,
                                expected_length=L, validate=validate)
        if crease:
            warnings.append(f"the crease was traced on an APSS map of support {support:.3g} mm ({frac:g} w): at "
                            f"the requested {support_mm:.3g} mm ({support_mm / args.w_mm:.2g} w) the faces are "
                            "smoothed into the crease and no ridge was found; the curvature map reported is the "
                            "requested one")
            return crease, "", support
    if not tried:
        return first, _support_hint(support_mm, args), None
    return first, (f"the APSS support ({support_mm:.2g} mm) is {support_mm / args.w_mm:.2g} of w = {args.w_mm:g} "
                   f"mm, and tracing again at {' and '.join(tried)} mm found no crease either; "), None


@dataclass(frozen=True)
class _Edge:
    """The sheet's own edge, as :func:`_end_distances` measures against it: ``distances(ends)``
    -> list of float (mm); ``bound`` the reach (mm) beyond which a point cloud's distances are
    lower bounds, None for a mesh."""

    distances: Callable
    bound: float | None = None


def _sheet_edge(vertices, faces, reach, min_extent):
    """``edge_for(crease) -> _Edge | None``: the sheet's own edge around a crease (polyline,
    mm), or None where it cannot be told.

    A mesh (``faces``): the boundary loops of the crease's own connected piece (a table or a
    second object scanned with the sheet has edges of its own) at least ``min_extent`` mm
    across (not holes, not the rings removed outliers leave); None when there is none (a
    closed surface, or one whose only openings are holes: a sheet scanned from both sides
    and fused).  A point cloud, or several fused scans whose union has no one edge
    (``faces`` None): the points within ``reach`` of each end that :func:`scan.trust.cloud_edge`
    finds on an edge (holes' rims included, so a hole near an end can only make the test
    pass); ``reach`` when there is none that near, a lower bound.  The mesh's loops and
    pieces are found once."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    from .trust import boundary_loops, cloud_edge

    V = np.asarray(vertices, float)
    tree = cKDTree(V)
    if faces is None or not len(faces):

        def distances(ends):
            out = []
            for e in np.asarray(ends, float):
                near = np.asarray(tree.query_ball_point(e, reach), np.int64)
                on = near[cloud_edge(V, tree, near)]
                out.append(float(np.linalg.norm(V[on] - e, axis=1).min()) if len(on) else float(reach))
            return out

        return lambda crease: _Edge(distances, float(reach))
    F = np.asarray(faces, np.int64)
    bv, loop, ext = boundary_loops(V, F)
    bv = bv[ext[loop] >= min_extent]
    if not len(bv):
        return lambda crease: None
    E = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    _, piece = connected_components(coo_matrix((np.ones(len(E)), (E[:, 0], E[:, 1])), shape=(len(V),) * 2),
                                    directed=False)

    def edge_for(crease):
        _, near = tree.query(np.asarray(crease, float))
        on = bv[np.isin(piece[bv], piece[near])]
        if not len(on):
            return None
        edge = cKDTree(V[on])
        return _Edge(lambda ends: [float(d) for d in edge.query(np.asarray(ends, float))[0]])

    return edge_for


def _end_distances(points, edge):
    """Distances (mm) of the crease's first and last points from the sheet's edge
    (``edge``: :func:`_sheet_edge`), or None when the edge is not known."""
    if edge is None:
        return None
    P = np.asarray(points, float)
    return edge.distances(P[[0, -1]])


def _end_problem(ends, w, bound=None):
    """Why a crease whose end lies inside the sheet is not the central crease (or None).

    The central crease runs from one end of the sheet to the other; a transverse crease
    traced from the free edge ends where it meets the central crease, at least w from the
    sheet's edge (the first transverse crease is w from the sheet's end, the free edges l
    from the central crease, and a half transverse crease, l long, passes the crease-length
    check only when l >= 0.75 (N+1) w > w).  ``MAX_END_TO_EDGE`` w separates the two.
    ``bound``: distances at it are lower bounds (a point cloud with no edge point that near)."""
    if ends is None or w is None:
        return None
    worst = max(ends)
    if worst > MAX_END_TO_EDGE * w:
        far = ("at least " if bound is not None and worst >= bound else "") + f"{worst:.1f} mm"
        return (f"the crease found ends {far} inside the sheet, away from its edge: the central crease runs from "
                f"one end of the sheet to the other, and a transverse crease meets it at least w = {w:g} mm from "
                "the edge, so this is probably a transverse crease; check --w-mm, and that the scan holds the "
                "whole sheet with its edges")
    return None


def _check_junctions(ev, N):
    """Refuse a crease along which fewer than half the junctions show a transverse fold:
    it is not the central crease (exit 3)."""
    if ev["n_junction_folds"] < MIN_JUNCTION_FRACTION * N:
        raise AnalysisError(
            f"only {ev['n_junction_folds']} of the N = {N} junctions along the crease found show a "
            "transverse crease's fold: the ridge followed is probably not the central crease"
        )


def _handler(args, out) -> dict:
    from .apss import apss_curvature
    from .io import ScanFormatError, clean_scan, load_scan, to_input_order, wound_inward
    from .trust import max_trusted_support

    if args.w_mm is not None and args.N is None:
        raise InputError("--w-mm needs --N (Eq. 1 divides by (N+1) w)")
    registration = None
    try:
        raws = []
        for path in args.mesh:
            raws.append(load_scan(path))
            log.info("read %s: %d vertices, %s faces", path, len(raws[-1].vertices),
                     "no" if raws[-1].faces is None else len(raws[-1].faces))
        if len(raws) > 1:
            from .register import RegistrationError, fuse_scans

            try:
                raw, regs = fuse_scans(raws)
            except RegistrationError as exc:
                raise AnalysisError(str(exc)) from None
            registration = [{"scan": str(p), "fitness": r.fitness, "rmse_mm": r.rmse_mm,
                             "icp_distance_mm": r.icp_distance_mm, "n_hypotheses": r.n_hypotheses,
                             "n_distinct": r.n_distinct, "transform": r.transform}
                            for p, r in zip(args.mesh, regs, strict=True)]
            log.info("fused %d scans: %d vertices", len(raws), len(raw.vertices))
        else:
            raw = raws[0]
        scan = clean_scan(raw)
    except ScanFormatError as exc:
        raise InputError(f"{exc}; give a PLY, OBJ or STL mesh in mm") from None
    warnings = []
    size = float(np.linalg.norm(np.ptp(scan.vertices, axis=0)))
    if not PLAUSIBLE_SIZE_MM[0] <= size <= PLAUSIBLE_SIZE_MM[1]:
        # lengths are read as mm; a scan in metres (or um) passes every other check
        warnings.append(f"the surface is {size:.3g} mm across: is the file in mm? (read as mm; a scan in "
                        f"metres would be {1000 * size:.3g} mm)" if size < PLAUSIBLE_SIZE_MM[0] else
                        f"the surface is {size:.3g} mm across: is the file in mm? (read as mm)")
    if wound_inward(scan.vertices, scan.faces):
        warnings.append("the closed surface's faces are wound inward (negative volume): normals and the "
                        "sign of H follow the winding and point inside (a sphere reads H = -1/R); "
                        "reverse the faces' order if that is not intended")
    n_removed = int((scan.input_to_clean < 0).sum())
    if n_removed:
        reasons = ", ".join(f"{k} {v}" for k, v in scan.removed.items() if v and k != "degenerate_faces")
        warnings.append(f"{n_removed} input vertices discarded ({reasons}); they are NaN in curvature.ply")
    try:
        curv = apss_curvature(scan.vertices, scan.normals, filter_scale=args.filter_scale,
                              support=args.support_mm,
                              eval_spacing=None if args.every_vertex else args.eval_spacing)
    except ValueError as exc:
        raise InputError(f"cannot compute the curvature: {exc}") from None
    tmap, trusted = _tracing_map(scan, args, curv)
    n_valid = int(np.isfinite(curv.mean).sum())
    if n_valid == 0:
        raise AnalysisError("the APSS fit failed everywhere; try a larger --filter-scale")
    frac = float(trusted.sum() / len(trusted))
    failed = 1.0 - n_valid / len(curv.mean)
    if failed > 0.5:
        warnings.append(f"the APSS fit failed at {100 * failed:.0f}% of the vertices (too few neighbours in "
                        "the support): try a larger --filter-scale")
    elif np.median(curv.support) > max_trusted_support(scan.vertices):
        warnings.append(f"the support ({np.median(curv.support):.3g} mm) is more than half the surface's size: "
                        "the fit spans the whole object, no curvature is trusted (try a smaller --filter-scale)")
    elif frac < 0.5:
        warnings.append(f"only {100 * frac:.0f}% of the vertices are a full support away from a boundary: "
                        "curvature elsewhere is biased (try a smaller --filter-scale)")
    med, p95 = _stats(curv.mean, trusted)
    support_mm = float(np.median(curv.support))
    result = {
        "n_vertices": int(scan.n_input),
        "n_vertices_used": int(len(scan.vertices)),
        "removed_vertices": {k: v for k, v in scan.removed.items() if k != "degenerate_faces"},
        "R_mm": None,
        "R_mm_ci95": None,
        "curvature_per_mm": None,
        "plane_normal": None,
        "crease_points": [],
        "vertices": [],
        "turning_angles_deg": [],
        "kappa_discrete_per_mm": None,
        "curvature": {
            "convention": "H = (k1+k2)/2, 1/mm; sphere with outward normals H = +1/R "
                          "(MeshLab's APSS 'Mean' is k1+k2 = 2H)",
            "method": "APSS (Guennebaud & Gross 2007), MeshLab filter conventions",
            "filter_scale": None if args.support_mm is not None else args.filter_scale,
            "support_mm": support_mm,
            "support_mm_p5_p95": [float(np.percentile(curv.support, 5)),
                                  float(np.percentile(curv.support, 95))],
            "median_H_per_mm": med,
            "p95_abs_H_per_mm": p95,
            "eval_spacing": None if args.every_vertex else args.eval_spacing,
            "evaluated_fraction": float(curv.evaluated.mean()),
            "n_trusted": int(trusted.sum()),
            "trusted_fraction": frac,
        },
        "regime": None,
        "regime_evidence": None,
        "n_scans": len(args.mesh),
        "registration": registration,
        "warnings": warnings,
    }
    if registration and min(r["fitness"] for r in registration) < 0.3:
        warnings.append("a scan overlaps the first by < 30% after registration: check the fusion")
    crease = None
    if not args.curvature_only:
        from accordion.measure import measure_crease
        from accordion.polyline import even_sampling

        from .crease import extract_crease
        from .regime import measure_regime

        L = (args.N + 1) * args.w_mm if args.N is not None and args.w_mm is not None else None
        measured = []  # (crease points, their evidence): the points are kept, so `is` is safe

        # several fused scans: their union's boundary is not the sheet's edge; the sheet's own
        # edge is at least a quarter of its crease across (a ring's diameter is L / pi)
        edge_of = (_sheet_edge(scan.vertices, scan.faces if len(args.mesh) == 1 else None,
                               1.5 * MAX_END_TO_EDGE * args.w_mm, 0.25 * L) if L is not None else None)

        def ends_and_problem(points):
            edge = edge_of(points)
            ends = _end_distances(points, edge)
            return ends, _end_problem(ends, args.w_mm, None if edge is None else edge.bound)

        def is_central(ct):
            # the central crease crosses the N transverse creases: its junctions show their folds
            ev = measure_regime(scan.vertices, ct.points, args.N, args.w_mm)
            measured.append((ct.points, ev))
            return ev["n_junction_folds"] >= MIN_JUNCTION_FRACTION * args.N and ends_and_problem(ct.points)[1] is None

        crease = extract_crease(scan.vertices, tmap.mean, tmap.normal, tmap.support, trusted=trusted,
                                expected_length=L, validate=is_central if L is not None else None)
        result["crease_support_mm"] = support_mm
        hint = _support_hint(support_mm, args)
        if not crease and hint:
            crease, hint, used = _trace_at_smaller_supports(scan, args, L, is_central, crease, support_mm, warnings)
            if crease:
                result["crease_support_mm"] = used
        if not crease:
            raise AnalysisError(f"no trustworthy central crease: {crease.message}; {hint}"
                                "use --curvature-only for surfaces that are not accordions")
        warnings.extend(crease.warnings)
        # the paper's R is the best-fit arc to the crease *curve*: every mm of it weighs the
        # same, so the fit sees the polyline resampled evenly (cross-sections dropped at
        # junctions and holes would otherwise under-weight those stretches)
        # (the crease points are smoothed along the crease over a support and the even
        # sampling adds more: independent errors only about one per support)
        m = measure_crease(even_sampling(crease.points), N=args.N, w=args.w_mm, towards=-crease.up,
                           correlation_length=crease.scale_mm)
        if not m:
            raise AnalysisError(f"the crease could not be measured: {m.message}")
        warnings.extend(m.warnings)
        d = m.to_dict("mm")
        _check_arc(d, crease, args.w_mm)
        d["n_crease_vertices"] = d.pop("n_vertices")
        result.update(d)
        result["plane_normal"] = m.plane.normal
        result["crease_points"] = crease.points
        result["vertices"] = m.to_input_frame(m.vertices_2d)
        result["crease_fold_deg"] = crease.fold_deg
        result["crease_end_to_edge_mm"] = None  # measured below with the pattern
        result["crease_fit_rms_mm"] = crease.rms_mm
        if math.isfinite(m.R) and m.fit.arc_angle_deg < 1.0:
            warnings.append("nearly straight: quote curvature_per_mm and its interval, not R")
        if L is not None:
            ev = next((e for pts, e in measured if pts is crease.points), None)
            if ev is None:
                ev = measure_regime(scan.vertices, crease.points, args.N, args.w_mm)
            note = _check_coverage(crease, L, args.w_mm, ev["junction_s_mm"], m.R, -crease.up, crease.scale_mm)
            if note:
                warnings.append(note)
            _check_junctions(ev, args.N)
            result["crease_end_to_edge_mm"], problem = ends_and_problem(crease.points)
            if problem:
                raise AnalysisError(problem)
            result["regime"] = ev["regime"]
            result["regime_evidence"] = ev
            if ev["regime"] is None:
                warnings.append(f"regime not decided: {ev['basis']}")
        else:
            warnings.append("regime not measured: it needs the pattern (--N and --w-mm)")
    if args.l_mm is not None and args.w_mm is not None:
        lw = args.l_mm / args.w_mm
        result["l_over_w"] = lw
        # paper (Figs. 3-6): l1 ~ 1.5 w, l2 ~ 9 w -- a prediction, never the measured regime
        result["regime_predicted"] = "I" if lw < 1.5 else ("II" if lw < 9.0 else "III")

    if out.root is not None:
        from .output import curvature_colours, ply_bytes, render_curvature

        fields = {}
        for name, arr in (("mean_curvature", curv.mean), ("gaussian_curvature", curv.gaussian),
                          ("k1", curv.k1), ("k2", curv.k2)):
            fields[name] = to_input_order(arr, scan.input_to_clean)
        tr_in = to_input_order(trusted.astype(float), scan.input_to_clean)
        fields["trusted"] = np.nan_to_num(tr_in).astype(np.uint8)
        lim = p95 if p95 else 1.0
        rgb = curvature_colours(fields["mean_curvature"], lim)
        out.write_bytes("curvature.ply", ply_bytes(raw.vertices, raw.faces, fields, rgb))
        out.write_with("curvature.png", lambda p: render_curvature(
            p, scan.vertices, scan.faces, curv.mean, lim,
            crease=None if crease is None else crease.points,
            title=f"{args.mesh[0].name}: APSS mean curvature H"))
        out.write_result("result.json", result)
    return result


def main(argv=None) -> int:
    """Entry point of ``analyze-scan``."""
    return run(_parser(), _handler, argv, inputs=lambda a: list(a.mesh))


if __name__ == "__main__":
    raise SystemExit(main())
