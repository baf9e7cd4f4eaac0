"""``measure-crease POINTS``: R, curvature, vertices and Eq. 1 of a crease curve.

POINTS is a CSV (columns x, y[, z] in mm; a header line is allowed), a ``.npy``
array of shape (n, 2) or (n, 3), or the JSON of another creaselab command (its
``crease_points`` or ``crease_px`` key).  The points must be ordered along the
crease.  This is the shared measurement that analyze-photo, analyze-scan and
simulate-accordion run internally, exposed for curves from other tools.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from .cli import AnalysisError, InputError, add_pattern_args, finite_float, make_parser, run
from .measure import measure_crease

__all__ = ["main", "load_points"]


def load_points(path: Path) -> np.ndarray:
    """Read an ordered (n, 2) or (n, 3) point list from CSV, NPY or creaselab JSON.

    Raises
    ------
    InputError
        Missing, unreadable, empty or malformed file.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such file")
    suffix = path.suffix.lower()
    try:
        if suffix == ".npy":
            try:
                P = np.load(path, allow_pickle=False)
            except (EOFError, ValueError, OSError) as exc:  # truncated, pickled or not a .npy
                raise InputError(f"{path}: not a readable .npy array ({exc})") from None
        elif suffix == ".json":
            data = json.loads(path.read_text())
            if isinstance(data, dict):
                for key in ("crease_points", "crease_px", "points"):
                    if key in data:
                        data = data[key]
                        break
                else:
                    raise InputError(f"{path}: JSON has no crease_points, crease_px or points key")
            P = np.asarray(data, dtype=float)
        else:
            text = path.read_text()
            rows = []
            for line_no, line in enumerate(text.splitlines(), 1):
                line = line.strip()
                if not line or line.startswith("#"):
                    continue
                parts = [p for p in line.replace(";", ",").replace("\t", ",").split(",") if p.strip()]
                if len(parts) == 1:
                    parts = line.split()
                try:
                    rows.append([float(p) for p in parts])
                except ValueError:
                    if rows:
                        raise InputError(f"{path}:{line_no}: not a number in {line[:60]!r}") from None
                    continue  # header line
            P = np.asarray(rows, dtype=float) if rows else np.zeros((0, 2))
    except InputError:
        raise
    except (OSError, UnicodeDecodeError, ValueError, TypeError) as exc:
        raise InputError(f"{path}: cannot read points ({exc})") from None
    if P.ndim != 2 or P.shape[1] not in (2, 3):
        raise InputError(f"{path}: expected n rows of 2 or 3 coordinates, got shape {P.shape}")
    if P.shape[0] < 3:
        raise InputError(f"{path}: need at least 3 points, got {P.shape[0]}")
    if not np.all(np.isfinite(P)):
        raise InputError(f"{path}: points contain NaN or inf")
    return P


def _parser() -> argparse.ArgumentParser:
    p = make_parser("measure-crease", __doc__.splitlines()[0].strip("`: "))
    p.add_argument("points", type=Path, help="CSV, NPY or creaselab JSON of ordered crease points (mm)")
    add_pattern_args(p)
    p.add_argument("--robust", choices=["none", "ransac", "cauchy"], default="none",
                   help="outlier handling of the circle fit (default none)")
    p.add_argument("--towards", type=str, default=None, metavar="X,Y[,Z]",
                   help="direction from the crease to the free edges (sign of the curvature)")
    p.add_argument("--no-vertices", action="store_true", help="treat the curve as smooth")
    return p


def _handler(args, out) -> dict:
    P = load_points(args.points)
    towards = None
    if args.towards:
        try:
            towards = np.array([finite_float(v) for v in args.towards.split(",")])
        except (argparse.ArgumentTypeError, ValueError) as exc:
            raise InputError(f"--towards: {exc}") from None
        if towards.shape != (P.shape[1],) or not np.any(towards):
            raise InputError(f"--towards needs {P.shape[1]} numbers, not all zero")
    if (args.N is None) != (args.w_mm is None) and args.w_mm is not None:
        raise InputError("--w-mm needs --N (Eq. 1 divides by (N+1) w)")
    m = measure_crease(
        P, N=args.N, w=args.w_mm, towards=towards,
        robust=None if args.robust == "none" else args.robust,
        detect=not args.no_vertices,
    )
    if not m:
        raise AnalysisError(f"{m.message}; check that the points are ordered along one crease")
    result = {"n_points": int(P.shape[0])}
    result.update(m.to_dict("mm"))
    result["plane_normal"] = None if m.plane is None else m.plane.normal
    result["vertices"] = m.to_input_frame(m.vertices_2d)
    result["warnings"] = list(m.warnings)
    if math.isfinite(m.R) and m.fit.arc_angle_deg < 1.0:
        result["warnings"].append("nearly straight: quote curvature_per_mm and its interval, not R")
    if out.root is not None:
        from .plots import plot_crease_fit

        out.write_with("fit.png", lambda p: plot_crease_fit(m, p, title=str(args.points.name)))
        out.write_result("result.json", result)
    return result


def main(argv=None) -> int:
    """Entry point of ``measure-crease``."""
    return run(_parser(), _handler, argv, inputs=lambda a: [a.points])


if __name__ == "__main__":
    raise SystemExit(main())
