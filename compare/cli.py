"""``compare-accordion EXPERIMENT``: experiment against simulation, side by side.

EXPERIMENT is a side photo (PNG/JPEG/TIFF) or the JSON of analyze-photo (scans:
the JSON of analyze-scan).  The pattern comes from --N --l-mm --w-mm [--t-mm], or a
metadata file beside the experiment (``<name>.pattern.json`` or ``pattern.json``
with keys N, l_mm, w_mm, t_mm).  The simulation is ``--sim result.json`` (from
simulate-accordion) or is run here at ``--resolution`` (coarse by default).
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import logging
import math
from pathlib import Path

import numpy as np

from accordion.cli import (
    AnalysisError,
    InputError,
    OutputDir,
    add_pattern_args,
    make_parser,
    positive_float,
    run,
    run_key,
)
from accordion.pattern import Pattern

__all__ = ["main", "load_pattern_metadata"]

log = logging.getLogger("creaselab.compare")
IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp"}
MESH_SUFFIXES = {".ply", ".obj", ".stl"}


def _parser() -> argparse.ArgumentParser:
    p = make_parser("compare-accordion", "Experiment (photo or scan) against simulation: R, regime, "
                    "alignment and the effective rest angle.")
    p.add_argument("experiment", type=Path,
                   help="photo, the JSON of analyze-photo / analyze-scan, or with --batch a CSV of experiments")
    p.add_argument("--batch", action="store_true",
                   help="EXPERIMENT is a CSV with columns file, N, l_mm, w_mm[, t_mm]: one table and Fig. 2")
    add_pattern_args(p)
    p.add_argument("--psi0-deg", type=positive_float, default=None,
                   help="rest angle of the simulation (90; with --sim: the simulation's own)")
    p.add_argument("--sim", type=Path, help="a simulate-accordion result.json to compare with")
    p.add_argument("--resolution", choices=["coarse", "medium", "fine"], default="coarse",
                   help="mesh of the simulations run here (coarse)")
    p.add_argument("--h-mm", type=positive_float, default=None,
                   help="element size of the simulations run here, mm (overrides --resolution)")
    p.add_argument("--fit-psi0", action="store_true",
                   help="find the rest angle whose simulated R equals the measured one")
    p.add_argument("--psi0-range", default="60,175", metavar="LO,HI", help="search range, deg (60,175)")
    p.add_argument("--db", type=Path, default=None,
                   help="sweep-accordion database: --fit-psi0 reuses its records of this pattern and mesh "
                        "and stores the simulations it runs there")
    p.add_argument("--scan-mesh", type=Path, default=None,
                   help="with an analyze-scan JSON: the scanned mesh, for ICP alignment and the deviation map")
    p.add_argument("--similarity", action="store_true",
                   help="align with a similarity (free scale) instead of a rigid motion")
    p.add_argument("--px-per-mm", type=positive_float, help="scale of a photo given as an image")
    p.add_argument("--checkerboard", metavar="COLSxROWS:SQUARE_MM", help="board in a photo given as an image")
    return p


def load_pattern_metadata(exp_path: Path) -> dict | None:
    """Pattern keys from ``<name>.pattern.json`` or ``pattern.json`` beside the experiment.

    Only numbers are read; no path in the file is followed.
    """
    for cand in (exp_path.with_suffix(".pattern.json"), exp_path.parent / "pattern.json"):
        if cand.is_file():
            try:
                d = json.loads(cand.read_text())
            except (OSError, ValueError) as exc:
                raise InputError(f"{cand}: not valid JSON ({exc})") from None
            if not isinstance(d, dict):
                raise InputError(f"{cand}: expected an object with N, l_mm, w_mm")
            return {k: d[k] for k in ("N", "l_mm", "w_mm", "t_mm") if k in d}
    return None


def _pattern(args, sim_params: dict | None = None) -> Pattern:
    """The pattern from the flags, else from a <name>.pattern.json beside the experiment, else
    from the --sim result's params (an outside check, 2026-12-13, was asked for the flags
    with a --sim result that holds N, l and w)."""
    meta = {}
    if args.N is None or args.l_mm is None or args.w_mm is None:
        meta = load_pattern_metadata(args.experiment) or {}
        if None in (meta.get("N"), meta.get("l_mm"), meta.get("w_mm")) and sim_params:
            meta = {k: sim_params[k] for k in ("N", "l_mm", "w_mm", "t_mm") if _finite(sim_params.get(k))}
    N = args.N if args.N is not None else meta.get("N")
    l_mm = args.l_mm if args.l_mm is not None else meta.get("l_mm")
    w_mm = args.w_mm if args.w_mm is not None else meta.get("w_mm")
    t_mm = meta.get("t_mm", args.t_mm) if args.N is None else args.t_mm
    if None in (N, l_mm, w_mm):
        raise InputError("the pattern is needed: give --N --l-mm --w-mm, or a <name>.pattern.json beside "
                         "the experiment")
    try:
        return Pattern.from_mm_deg(N, l_mm, w_mm, t_mm, psi0_deg=90.0 if args.psi0_deg is None else args.psi0_deg)
    except (ValueError, TypeError) as exc:
        raise InputError(f"pattern: {exc}") from None


def _experiment(args, pattern: Pattern) -> tuple[str, dict, object]:
    """(kind, JSON result, analysis object or None)."""
    path = args.experiment
    if not path.is_file():
        raise InputError(f"{path}: no such file")
    if path.suffix.lower() == ".json":
        try:
            d = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            raise InputError(f"{path}: not valid JSON ({exc})") from None
        if not isinstance(d, dict) or "error" in d:
            raise InputError(f"{path}: not a successful analyze-photo / analyze-scan result")
        if "crease_px" in d:
            return "photo", _checked(d, path, "crease_px", 2), None
        if "crease_points" in d and "n_vertices" in d:
            return "scan", _checked(d, path, "crease_points", 3), None
        raise InputError(f"{path}: neither an analyze-photo nor an analyze-scan result")
    if path.suffix.lower() in IMAGE_SUFFIXES:
        from photo.analyze import PhotoOptions, analyze_photo
        from photo.io import load_image
        from photo.scale import parse_checkerboard

        try:
            grey = load_image(path).grey
            board = parse_checkerboard(args.checkerboard) if args.checkerboard else None
        except (FileNotFoundError, ValueError) as exc:
            raise InputError(str(exc)) from None
        res = analyze_photo(grey, PhotoOptions(N=pattern.N, w_mm=pattern.w, l_mm=pattern.l,
                                               px_per_mm=args.px_per_mm, checkerboard=board))
        if not res:
            raise AnalysisError(f"{path.name}: {res.message}")
        return "photo", res.to_dict(), (res, grey)
    if path.suffix.lower() in MESH_SUFFIXES:
        import contextlib

        from scan.cli import main as scan_main

        buf_out, buf_err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(buf_out), contextlib.redirect_stderr(buf_err):
            code = scan_main([str(path), "--json", "--N", str(pattern.N), "--w-mm", str(pattern.w),
                              "--l-mm", str(pattern.l)])
        d = json.loads(buf_out.getvalue())
        if code != 0:
            err = (InputError if code == 2 else AnalysisError)
            raise err(f"{path.name}: {d.get('error')}")
        return "scan", d, None
    raise InputError(f"{path}: unsupported experiment (a photo, a mesh, or an analyze-* JSON)")


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _checked(d: dict, path: Path, crease_key: str, dim: int) -> dict:
    """An analyze-photo / analyze-scan JSON whose numbers compare-accordion uses, checked
    (exit 2 on a malformed one instead of an internal error deep in the comparison; outside
    check, 2026-12-13: R_mm "abc", NaN or negative, a one-number interval, px_per_mm null or
    0, a crease of one point each went through or crashed)."""
    def bad(what):
        return InputError(f"{path}: {what}; is it an unedited analyze-photo / analyze-scan result?")

    for key in ("R_mm", "curvature_per_mm", "px_per_mm", "kappa_discrete_per_mm", "R_vertex_mm"):
        v = d.get(key)
        if v is not None and not _finite(v):
            raise bad(f"{key} must be a finite number or null, got {v!r}")
    for key in ("R_mm", "px_per_mm", "R_vertex_mm"):
        if d.get(key) is not None and not d[key] > 0:
            raise bad(f"{key} must be positive, got {d[key]!r}")
    for key in ("R_mm_ci95", "curvature_per_mm_ci95"):
        v = d.get(key)
        if v is not None and not (isinstance(v, list) and len(v) == 2 and all(x is None or _finite(x) for x in v)):
            raise bad(f"{key} must be [lo, hi] or null, got {v!r}")
    try:
        C = np.asarray(d[crease_key], dtype=float)
    except (TypeError, ValueError):
        raise bad(f"{crease_key} is not a list of points") from None
    if C.ndim != 2 or C.shape[1] != dim or len(C) < 3 or not np.all(np.isfinite(C)):
        raise bad(f"{crease_key} must hold at least 3 finite points of {dim} coordinates")
    if crease_key == "crease_px" and d.get("px_per_mm") is None and d.get("R_mm") is not None:
        raise bad("px_per_mm is missing while R_mm is given")
    return d


def _check_sim_pattern(args, pattern: Pattern, sim: dict) -> Pattern:
    """The pattern of a --sim result against the one given: N, l and w must agree (exit 2;
    outside check, 2026-12-13: a N=7 l=80 simulation was compared under flags N=13 l=61 and
    the report named the flags' pattern); its Psi0 is taken unless --psi0-deg was given."""
    params = sim.get("params") if isinstance(sim.get("params"), dict) else {}
    given = {"N": pattern.N, "l_mm": pattern.l, "w_mm": pattern.w}
    for key, v in given.items():
        q = params.get(key)
        if _finite(q) and not math.isclose(float(q), float(v), rel_tol=1e-6, abs_tol=1e-9):
            raise InputError(f"--sim {args.sim} was simulated with {key} = {q:g}, but the pattern here has "
                             f"{key} = {v:g}; give the pattern of that simulation")
    psi = params.get("psi0_deg")
    if _finite(psi) and not math.isclose(float(psi), pattern.psi0_deg, abs_tol=1e-6):
        if args.psi0_deg is not None:
            raise InputError(f"--sim {args.sim} was simulated at Psi0 = {psi:g} deg, not at --psi0-deg "
                             f"{pattern.psi0_deg:g}")
        pattern = pattern.replace(psi0=math.radians(float(psi)))
    return pattern


def _pattern_warnings(kind: str, exp: dict, pattern: Pattern) -> list:
    """What in the experiment contradicts the pattern compared with it."""
    v = exp.get("vertices_px" if kind == "photo" else "vertices")
    n = 0 if v is None else len(v)
    if n and n != pattern.N:
        return [f"the experiment shows {n} vertices but the pattern has N = {pattern.N}: is it the same "
                "sheet?"]
    return []


def _load_sim(path: Path) -> dict:
    try:
        d = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise InputError(f"--sim {path}: not valid JSON ({exc})") from None
    if not isinstance(d, dict) or "crease_points" not in d or "R_mm" not in d:
        raise InputError(f"--sim {path}: not a simulate-accordion result")
    return d


def _batch(args, out) -> dict:
    import copy

    from .batch import BATCH_KEYS, fig2_png, phase_png, read_batch
    from .figures import NUMBER_ROWS  # noqa: F401  (same report style)
    from .report import embed_png, render_report

    try:
        items = read_batch(args.experiment)
    except (OSError, ValueError) as exc:
        raise InputError(str(exc)) from None
    rows, worst = [], 0
    for i, it in enumerate(items, 1):
        log.info("[%d/%d] %s", i, len(items), it["name"])
        a = copy.copy(args)
        a.experiment, a.batch, a.N, a.l_mm, a.w_mm, a.t_mm = it["file"], False, it["N"], it["l_mm"], it["w_mm"], \
            it["t_mm"]
        row = {"file": it["name"], "N": it["N"], "l_mm": it["l_mm"], "w_mm": it["w_mm"], "t_mm": it["t_mm"],
               "l_over_w": it["l_mm"] / it["w_mm"]}
        key = run_key(it["file"], sorted((k, v) for k, v in it.items() if k != "file"),
                      (args.resolution, args.h_mm, args.psi0_deg, args.fit_psi0, args.psi0_range, args.similarity,
                       args.px_per_mm, args.checkerboard))
        cached = out.resumable(f"row_{i:04d}.json", key)
        if cached is not None:
            log.info("[%d/%d] %s: already compared (resumed)", i, len(items), it["name"])
            rows.append(cached)
            if cached["status"] != "ok":
                worst = max(worst, int(cached.get("exit_code") or 3))
            continue
        try:
            r = _single(a, OutputDir(None))
            row.update({k: r.get(k) for k in ("R_exp_mm", "R_sim_mm", "R_ratio", "regime_exp", "regime_sim")})
            ci = r.get("R_exp_mm_ci95") or [None, None]
            row.update({"status": "ok", "R_exp_lo_mm": ci[0], "R_exp_hi_mm": ci[1], "error": None})
        except (InputError, AnalysisError) as exc:
            row.update({"status": "failed", "error": str(exc), "exit_code": exc.exit_code})
            worst = max(worst, exc.exit_code)
        for src, dst in (("R_exp_mm", "R_exp_over_l"), ("R_sim_mm", "R_sim_over_l")):
            v = row.get(src)
            row[dst] = None if v is None else v / it["l_mm"]
        row["run_key"] = key
        if out.root is not None:
            out.write_json(f"row_{i:04d}.json", row)  # atomic: a killed batch resumes from here
        rows.append(row)
    buf = io.StringIO()
    wr = csv.DictWriter(buf, fieldnames=BATCH_KEYS, extrasaction="ignore")
    wr.writeheader()
    for r in rows:
        wr.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in BATCH_KEYS})
    summary = {"n_experiments": len(rows), "n_failed": sum(r["status"] != "ok" for r in rows), "rows": rows}
    if out.root is not None:
        out.write_text("batch.csv", buf.getvalue())
        f2, ph = fig2_png(rows), phase_png(rows)
        out.write_bytes("fig2.png", f2)
        out.write_bytes("phase_diagram.png", ph)
        head = "".join(f"<th>{k}</th>" for k in BATCH_KEYS)
        body = "".join("<tr>" + "".join(f"<td>{'' if r.get(k) is None else r.get(k)}</td>" for k in BATCH_KEYS)
                       + "</tr>" for r in rows)
        html = render_report(f"creaselab batch comparison: {args.experiment.name}",
                             [("Experiments (all also in batch.json)", f"<table><tr>{head}</tr>{body}</table>")],
                             [("R/l against l/w", embed_png(f2)), ("phase diagram", embed_png(ph))])
        out.write_text("report.html", html)
        out.write_json("batch.json", summary)
    if worst:
        raise (InputError if worst == 2 else AnalysisError)(
            f"{summary['n_failed']} of {len(rows)} experiments failed; see batch.csv", result=summary)
    return summary


def _handler(args, out) -> dict:
    if args.batch:
        return _batch(args, out)
    return _single(args, out)


def _single(args, out) -> dict:
    from .compare import align_photo, compare_numbers
    from .simulation import curvature_of, load_simulation, run_simulation

    try:
        psi_lo, psi_hi = (float(v) for v in args.psi0_range.split(","))
    except ValueError:
        raise InputError(f"--psi0-range must be LO,HI in degrees, got {args.psi0_range!r}") from None
    if not (0 < psi_lo < psi_hi <= 180):
        raise InputError("--psi0-range must satisfy 0 < LO < HI <= 180")
    from .figures import REPORT_FILES

    out.check(REPORT_FILES)  # before any work: no half report beside a refusal
    sim_json = _load_sim(args.sim) if args.sim is not None else None
    params = sim_json.get("params") if sim_json is not None and isinstance(sim_json.get("params"), dict) else None
    pattern = _pattern(args, params)
    kind, exp, analysis = _experiment(args, pattern)
    if exp.get("R_mm") is None:
        raise AnalysisError("the experiment has no R in mm (no scale): give --px-per-mm, --checkerboard or the "
                            "pattern")
    if args.sim is not None:
        pattern = _check_sim_pattern(args, pattern, sim_json)
        sim = load_simulation(args.sim, sim_json)
    else:
        log.info("simulating N=%d l=%g w=%g psi0=%g (%s)", pattern.N, pattern.l, pattern.w, pattern.psi0_deg,
                 args.resolution)
        sim = run_simulation(pattern, args.resolution, h_mm=args.h_mm)
        if sim is None:
            raise AnalysisError("the simulation of the pattern did not converge; try --resolution or --sim")
    result = {"experiment": str(args.experiment), "experiment_kind": kind, "pattern": pattern.to_dict(),
              "simulation_resolution": sim.summary.get("resolution")}
    result["warnings"] = _pattern_warnings(kind, exp, pattern)
    if sim.summary.get("resolution") == "coarse":
        # outside check (2026-12-13): R_ratio 3.0 against a coarse simulation, no word
        result["warnings"].append("the simulation is the coarse bar-and-hinge model, a quick look: its R is far "
                                  "from the shell model's (N=13 l=60 w=14.3: 31-41 mm against 96-97 mm at medium, "
                                  "docs/sim.md); compare with --resolution medium or a --sim of your own")
    result.update(compare_numbers(exp, sim.summary))
    result["alignment_rms_mm"] = None
    result["crease_alignment"] = align_photo(exp, sim.crease, args.similarity) if kind == "photo" else None
    result["scan_alignment"] = None
    deviation = None
    mesh_path = args.scan_mesh if args.scan_mesh is not None else (
        args.experiment if args.experiment.suffix.lower() in MESH_SUFFIXES else None)
    if kind == "scan" and mesh_path is not None:
        if sim.vertices is None:
            raise InputError("aligning a scan needs the simulated surface: give --sim with a state.ply beside it, "
                             "or let compare-accordion simulate")
        from scan.io import ScanFormatError, load_scan

        from .align import align_scan

        try:
            raw = load_scan(mesh_path)
        except (ScanFormatError, OSError, ValueError) as exc:
            raise InputError(f"{mesh_path}: {exc}") from None
        al = align_scan(sim.vertices, sim.faces, sim.crease, raw.vertices, np.asarray(exp["crease_points"], float),
                        similarity=args.similarity)
        deviation = (raw.vertices, al.pop("deviation_mm"))
        result["scan_alignment"] = al
        result["alignment_rms_mm"] = al["rms_mm"]
    result["psi0_eff_deg"] = None
    result["psi0_eff_ci95_deg"] = None
    result["psi0_fit"] = None
    result["regime_sim_at_psi0_eff"] = None
    result["regime_sim_at_psi0_eff_from_deg"] = None
    result["regimes_agree_at_psi0_eff"] = None
    if args.fit_psi0:
        from .psi0 import fit_psi0

        lo, hi = psi_lo, psi_hi
        k_exp = exp.get("curvature_per_mm")
        k_ci = exp.get("curvature_per_mm_ci95")

        store = _SweepStore(args.db, pattern, args.resolution, args.h_mm) if args.db is not None else None
        regimes = store.regimes if store is not None else {}  # Psi0 -> regime of each simulation

        def k_sim(psi):
            log.info("  psi0 = %.3f deg", psi)
            if store is not None:
                return store.simulate(psi)
            s = run_simulation(pattern.replace(psi0=math.radians(psi)), args.resolution, h_mm=args.h_mm)
            if s is not None:
                regimes[float(psi)] = s.summary.get("regime")
            return math.nan if s is None else curvature_of(s.summary)

        try:
            fit = fit_psi0(k_sim, k_exp, tuple(k_ci) if k_ci and None not in k_ci else None, lo_deg=lo, hi_deg=hi,
                           known=store.known() if store is not None else None)
        finally:
            if store is not None:
                store.close()
        result["psi0_fit"] = {"success": fit.success, "message": fit.message,
                              "evaluations": [list(e) for e in fit.evaluations],
                              "resolution": args.resolution if args.h_mm is None else f"h={args.h_mm:g} mm",
                              "records_reused": store.reused if store is not None else 0,
                              "simulations_run": store.ran if store is not None else len(fit.evaluations)}
        if not fit:
            raise AnalysisError(fit.message, result=result)
        result["psi0_eff_deg"] = fit.psi0_deg
        result["psi0_eff_ci95_deg"] = list(fit.psi0_ci95_deg)
        # the regime of the simulation nearest the effective rest angle (the root finder
        # evaluates next to it): the one to hold the experiment's regime against
        if regimes:
            near = min(regimes, key=lambda p: abs(p - fit.psi0_deg))
            result["regime_sim_at_psi0_eff"] = regimes[near]
            result["regime_sim_at_psi0_eff_from_deg"] = near
            result["regimes_agree_at_psi0_eff"] = (None if regimes[near] is None or exp.get("regime") is None
                                                   else regimes[near] == exp.get("regime"))
    if out.root is not None:
        from .figures import write_report

        write_report(out, result, exp, sim, analysis, deviation)
    return result


class _SweepStore:
    """Simulations of one pattern at varying Psi0, read from and written to a sweep database
    (the records of ``sweep-accordion``, same keys), so that fits reuse earlier work."""

    def __init__(self, db: Path, pattern, resolution: str, h_mm: float | None):
        from sim.sweep import canonical, open_db

        try:
            self.con = open_db(db)
        except Exception as exc:  # noqa: BLE001 - sqlite3 errors of many kinds
            raise InputError(f"cannot open the database {db}: {exc}") from None
        self.base = canonical({"N": pattern.N, "l_mm": pattern.l, "w_mm": pattern.w, "t_mm": pattern.t,
                               "E_GPa": pattern.E / 1000.0, "nu": pattern.nu, "psi0_deg": 90.0,
                               "resolution": "medium" if h_mm is not None and resolution == "coarse" else resolution,
                               "h_mm": h_mm, "holes": False})
        self.reused = 0
        self.ran = 0
        self.regimes = {}

    def _same(self, params: dict) -> bool:
        return all(params.get(k) == v for k, v in self.base.items() if k != "psi0_deg")

    def known(self) -> dict[float, float]:
        """Psi0 -> curvature of the converged records of this pattern and mesh."""
        from sim.sweep import records

        out = {}
        for rec in records(self.con, "ok"):
            k = (rec["result"] or {}).get("curvature_per_mm")
            if self._same(rec["params"]) and k is not None:
                out[float(rec["params"]["psi0_deg"])] = float(k)
                self.regimes[float(rec["params"]["psi0_deg"])] = rec["result"].get("regime")
        self.reused = len(out)
        return out

    def simulate(self, psi_deg: float) -> float:
        from sim.sweep import run_one, store

        rec = run_one({**self.base, "psi0_deg": psi_deg})
        store(self.con, rec)
        self.ran += 1
        k = (rec["result"] or {}).get("curvature_per_mm") if rec["status"] == "ok" else None
        if k is not None:
            self.regimes[float(psi_deg)] = rec["result"].get("regime")
        return math.nan if k is None else float(k)

    def close(self) -> None:
        self.con.close()


def main(argv=None) -> int:
    """Entry point of ``compare-accordion``."""
    return run(_parser(), _handler, argv,
               inputs=lambda a: [a.experiment, *([a.sim] if a.sim else []), *([a.scan_mesh] if a.scan_mesh else [])],
               resumable=True)




if __name__ == "__main__":
    raise SystemExit(main())
