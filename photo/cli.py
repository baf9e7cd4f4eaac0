"""``analyze-photo IMAGE [IMAGE ...]`` and ``calibrate-camera IMAGE ...``."""

from __future__ import annotations

import argparse
import csv
import io
import logging
import math
from pathlib import Path

from accordion.cli import (
    AnalysisError,
    InputError,
    add_pattern_args,
    make_parser,
    positive_float,
    run,
    run_key,
)

__all__ = ["main", "main_calibrate"]

log = logging.getLogger("creaselab.photo")

CSV_KEYS = ["image", "status", "R_px", "R_mm", "R_mm_lo", "R_mm_hi", "curvature_per_mm", "R_vertex_mm",
            "kappa_discrete_per_mm", "arc_angle_deg", "fit_rms_px", "n_vertices", "px_per_mm",
            "scale_source", "blur_px", "error"]


def _parser() -> argparse.ArgumentParser:
    p = make_parser("analyze-photo", "Central crease, vertices, R and curvature from side photos of accordions.")
    p.add_argument("images", nargs="+", type=Path, help="PNG, JPEG or TIFF side photos (8 or 16 bit)")
    p.add_argument("--px-per-mm", type=positive_float, help="known scale in the crease's plane")
    add_pattern_args(p)
    p.add_argument("--checkerboard", metavar="COLSxROWS:SQUARE_MM",
                   help="calibration board in the focal plane (inner corners, e.g. 6x4:10)")
    p.add_argument("--camera", type=Path, help="camera file from calibrate-camera: undistort first")
    p.add_argument("--up-deg", type=float, default=90.0,
                   help="direction from the free edges to the crease, degrees counter-clockwise from "
                        "image right (90 = image up, the default)")
    p.add_argument("--polarity", choices=["auto", "bright", "dark"], default="auto",
                   help="is the sheet brighter or darker than its surroundings (default auto)")
    return p


def _options(args):
    from .analyze import PhotoOptions
    from .scale import parse_checkerboard

    board = None
    if args.checkerboard:
        try:
            board = parse_checkerboard(args.checkerboard)
        except ValueError as exc:
            raise InputError(str(exc)) from None
    if not math.isfinite(args.up_deg):
        raise InputError("--up-deg must be a finite angle")
    if args.w_mm is not None and args.N is None:
        raise InputError("--w-mm needs --N (Eq. 1 and the pattern-length scale use (N+1) w)")
    a = math.radians(args.up_deg)
    return PhotoOptions(N=args.N, w_mm=args.w_mm, l_mm=args.l_mm, px_per_mm=args.px_per_mm,
                        checkerboard=board, up=(math.cos(a), -math.sin(a)), polarity=args.polarity)


#: the files one analysed image writes (with a prefix per image in a batch)
IMAGE_FILES = ("overlay.png", "profile.png", "result.json")


def _analyze_one(path: Path, opts, cam, out, prefix: str) -> dict:
    from .analyze import analyze_photo
    from .camera import undistort
    from .io import load_image
    from .overlay import overlay_image, plot_profile

    try:
        photo = load_image(path)
    except FileNotFoundError as exc:
        raise InputError(str(exc)) from None
    except ValueError as exc:
        raise InputError(str(exc)) from None
    grey = photo.grey
    if cam is not None:
        try:
            grey = undistort(grey, cam)
        except ValueError as exc:
            raise InputError(f"{path}: {exc}") from None
    log.debug("%s: %dx%d px, %d bit%s", path.name, grey.shape[1], grey.shape[0], photo.bit_depth,
             ", EXIF orientation applied" if photo.exif_rotated else "")
    res = analyze_photo(grey, opts)
    d = {"image": str(path), "image_size_px": [grey.shape[1], grey.shape[0]], "bit_depth": photo.bit_depth,
         "exif_rotated": photo.exif_rotated, "undistorted": cam is not None}
    d.update(res.to_dict())
    if out.root is not None:
        import cv2

        ov = overlay_image(grey, res)
        out.write_with(f"{prefix}overlay.png", lambda p: cv2.imwrite(str(p), ov) or _raise(p))
        if res.success and res.profile.get("s_px") is not None and len(res.profile["s_px"]):
            out.write_with(f"{prefix}profile.png", lambda p: plot_profile(res, p))
    if not res.success:
        d["error"] = res.message
    return d


def _raise(p):
    raise OSError(f"could not encode {p}")


def _handler(args, out) -> dict:
    opts = _options(args)
    cam = None
    if args.camera is not None:
        from .camera import load_camera

        try:
            cam = load_camera(args.camera)
        except ValueError as exc:
            raise InputError(str(exc)) from None
    if len(args.images) == 1:
        path = args.images[0]
        # before any file is written (outside check, 2026-12-13: a foreign result.json was
        # refused after overlay.png and profile.png had been written beside it)
        out.check(IMAGE_FILES)
        d = _analyze_one(path, opts, cam, out, "")
        if "error" in d:
            msg = d.pop("error")
            out.write_json("result.json", {**d, "error": msg, "exit_code": 3})
            raise AnalysisError(f"{path.name}: {msg}", result=d)
        out.write_result("result.json", d)
        return d
    # Batch: one row per image; per-image files in a subfolder named after the image.
    results, rows, worst = [], [], 0
    stems = [p.stem for p in args.images]
    prefixes = [f"{p.stem}_" if stems.count(p.stem) == 1 else f"{i:03d}_{p.stem}_" for i, p in enumerate(args.images)]
    out.check(["results.csv", "results.json"] + [f"{q}{n}" for q in prefixes
                                                   for n in IMAGE_FILES])
    for i, path in enumerate(args.images):
        prefix = prefixes[i]
        key = run_key(path, opts, None if cam is None else cam.to_dict())
        done = out.resumable(f"{prefix}result.json", key)
        if done is not None:
            log.info("[%d/%d] %s: already analysed (resumed)", i + 1, len(args.images), path)
            d, code = done, int(done.get("exit_code", 0))
        else:
            log.info("[%d/%d] %s", i + 1, len(args.images), path)
            try:
                d = _analyze_one(path, opts, cam, out, prefix)
                code = 3 if "error" in d else 0
            except InputError as exc:
                d, code = {"image": str(path), "error": str(exc)}, 2
            d["run_key"] = key
        worst = max(worst, code)
        d["exit_code"] = code
        results.append(d)
        lo_hi = d.get("R_mm_ci95") or [None, None]
        rows.append({"image": str(path), "status": "ok" if code == 0 else "failed",
                     "R_mm_lo": lo_hi[0], "R_mm_hi": lo_hi[1],
                     **{k: d.get(k) for k in CSV_KEYS if k not in ("image", "status", "R_mm_lo", "R_mm_hi")}})
        if out.root is not None:
            out.write_json(f"{prefix}result.json", d)
    buf = io.StringIO()
    wr = csv.DictWriter(buf, fieldnames=CSV_KEYS)
    wr.writeheader()
    for r in rows:
        wr.writerow({k: ("" if v is None else v) for k, v in r.items()})
    out.write_text("results.csv", buf.getvalue())
    summary = {"n_images": len(results), "n_failed": sum(r["exit_code"] != 0 for r in results),
               "results": results}
    out.write_json("results.json", summary)
    if worst:
        failed = [Path(r["image"]).name for r in results if r["exit_code"]]
        err = InputError if worst == 2 and all(r["exit_code"] == 2 for r in results if r["exit_code"]) \
            else AnalysisError
        raise err(f"{len(failed)} of {len(results)} images failed ({', '.join(failed[:5])}"
                  f"{'...' if len(failed) > 5 else ''}); see results.csv", result=summary)
    return summary


def main(argv=None) -> int:
    """Entry point of ``analyze-photo``."""
    return run(_parser(), _handler, argv,
               inputs=lambda a: [*a.images, *([a.camera] if a.camera else [])], resumable=True)


# ---------------------------------------------------------------- calibrate-camera
def _cal_parser() -> argparse.ArgumentParser:
    p = make_parser("calibrate-camera", "Lens calibration from checkerboard photos (writes camera.json).")
    p.add_argument("images", nargs="+", type=Path, help="photos of a checkerboard in several poses")
    p.add_argument("--checkerboard", required=True, metavar="COLSxROWS:SQUARE_MM",
                   help="inner corners and square size, e.g. 9x6:10")
    return p


def _cal_handler(args, out) -> dict:
    from .camera import calibrate
    from .io import load_image
    from .scale import parse_checkerboard

    try:
        cols, rows, sq = parse_checkerboard(args.checkerboard)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    greys = []
    for p in args.images:
        try:
            greys.append(load_image(p).grey)
        except (FileNotFoundError, ValueError) as exc:
            raise InputError(str(exc)) from None
    try:
        cam = calibrate(greys, cols, rows, sq)
    except ValueError as exc:
        raise AnalysisError(str(exc)) from None
    d = cam.to_dict()
    if cam.rms_px > 1.0:
        d["warnings"] = [f"re-projection error {cam.rms_px:.2f} px > 1 px: check the board and the photos"]
    else:
        d["warnings"] = []
    out.write_json("camera.json", d)
    return d


def main_calibrate(argv=None) -> int:
    """Entry point of ``calibrate-camera``."""
    return run(_cal_parser(), _cal_handler, argv, inputs=lambda a: list(a.images))


if __name__ == "__main__":
    raise SystemExit(main())



