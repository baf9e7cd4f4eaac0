"""Files written by simulate-accordion: PLY, VTU (meshio), FOLD 1.2, SVG crease pattern, PNG.

Lengths in mm.  FOLD (edemaine/fold, spec 1.2): ``edges_foldAngle`` in degrees, 0 flat,
valley positive, mountain negative, the same sign as :func:`sim.hinge.fold_angle`.
"""

from __future__ import annotations

import json
import math

import numpy as np

__all__ = ["ply_bytes", "write_vtu", "crease_assignment", "fold_dict", "crease_svg", "write_shape_png"]


def ply_bytes(x: np.ndarray, faces: np.ndarray, mean_curvature: np.ndarray) -> bytes:
    """ASCII PLY of a triangle mesh with the float vertex property ``mean_curvature`` (H, 1/mm)."""
    lines = ["ply", "format ascii 1.0", "comment creaselab simulate-accordion, mm, H = (k1 + k2)/2",
             f"element vertex {len(x)}", "property float x", "property float y", "property float z",
             "property float mean_curvature", f"element face {len(faces)}",
             "property list uchar int vertex_indices", "end_header"]
    body = [f"{p[0]:.6g} {p[1]:.6g} {p[2]:.6g} {h:.6g}" for p, h in zip(x, mean_curvature, strict=True)]
    body += [f"3 {f[0]} {f[1]} {f[2]}" for f in faces]
    return ("\n".join(lines + body) + "\n").encode("ascii")


def write_vtu(path, x: np.ndarray, faces: np.ndarray, mean_curvature: np.ndarray) -> None:
    """VTU (VTK unstructured grid) through meshio, with point data ``mean_curvature``."""
    import meshio

    meshio.Mesh(np.asarray(x, float), [("triangle", np.asarray(faces, int))],
                point_data={"mean_curvature": np.asarray(mean_curvature, float)}).write(
        str(path), file_format="vtu")


def crease_assignment(X: np.ndarray, edges: np.ndarray, pattern) -> list:
    """'M', 'V' or 'F' per edge from the crease pattern, not from the folded shape.

    An edge whose two flat end points lie on a crease line of ``pattern`` takes that
    crease's assignment, however little it is folded (the mesh's own classification,
    :func:`sim.mesh._classify`); every other edge is a face edge ('F').

    Parameters
    ----------
    X : (n, 2) or (n, 3) float ndarray, mm
        Flat positions (the sheet in its plane, central crease on x = 0).
    edges : (e, 2) int ndarray
    pattern : accordion.pattern.Pattern
    """
    from .mesh import BENDING, _classify

    kind, sign, _ = _classify(np.asarray(X, float), np.asarray(edges, int), pattern)
    return np.where(kind == BENDING, "F", np.where(sign > 0, "M", "V")).tolist()


def fold_dict(x: np.ndarray, X: np.ndarray, edges: np.ndarray, assignment: list, fold_deg: np.ndarray,
              faces: np.ndarray, target_deg: np.ndarray | None = None) -> dict:
    """FOLD 1.2 object with the crease pattern (frame 0) and the folded form (frame 1).

    Parameters
    ----------
    x, X : (n, 3) float ndarray, mm
        Folded and flat positions.
    edges : (e, 2) int ndarray
    assignment : list of str
        'M', 'V', 'F' (flat, face edge) or 'B' (boundary) per edge.
    fold_deg : (e,) float ndarray
        Fold angles of the folded form, degrees, valley positive (every edge: face edges
        bend too); the folded frame carries them.
    faces : (m, 3) int ndarray
    target_deg : (e,) float ndarray, optional
        Fold angles of the crease pattern frame: the creases' rest fold angles, what a FOLD
        simulator (Origami Simulator) folds towards (0 on face and boundary edges).
        Default: ``fold_deg`` on M/V edges, 0 elsewhere.
    """
    asg = np.asarray(assignment)
    if target_deg is None:
        target_deg = np.where(np.isin(asg, ["M", "V"]), fold_deg, 0.0)
    return {
        "file_spec": 1.2,
        "file_creator": "creaselab simulate-accordion",
        "file_classes": ["singleModel"],
        "frame_classes": ["creasePattern"],
        "frame_unit": "mm",
        "vertices_coords": np.asarray(X)[:, :2].tolist(),
        "edges_vertices": np.asarray(edges).tolist(),
        "edges_assignment": list(assignment),
        "edges_foldAngle": [round(float(v), 6) for v in target_deg],
        "faces_vertices": np.asarray(faces).tolist(),
        "file_frames": [{
            "frame_classes": ["foldedForm"],
            "frame_inherit": True,
            "frame_parent": 0,
            "vertices_coords": np.asarray(x).tolist(),
            "edges_foldAngle": [round(float(v), 6) for v in fold_deg],
        }],
    }


def crease_svg(pattern) -> str:
    """The crease pattern as SVG (mm; mountains red solid, valleys blue dashed)."""
    l, L = pattern.l, pattern.central_crease_length
    pad = 2.0
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{2 * l + 2 * pad}mm" height="{L + 2 * pad}mm" '
           f'viewBox="{-l - pad} {-pad} {2 * l + 2 * pad} {L + 2 * pad}">',
           f'<rect x="{-l}" y="0" width="{2 * l}" height="{L}" fill="none" stroke="black" '
           'stroke-width="0.2"/>']
    for c in pattern.creases():
        style = 'stroke="red"' if c.assignment == "M" else 'stroke="blue" stroke-dasharray="1,0.6"'
        out.append(f'<line x1="{c.start[0]}" y1="{c.start[1]}" x2="{c.end[0]}" y2="{c.end[1]}" {style} '
                   f'stroke-width="0.3"><title>{c.kind} {c.index} {c.side} {c.assignment}</title></line>')
    out.append("</svg>")
    return "\n".join(out) + "\n"


def write_shape_png(path, x: np.ndarray, faces: np.ndarray, H: np.ndarray, title: str = "") -> None:
    """3D view of the equilibrium coloured by mean curvature (1/m, like the paper's figures)."""
    from matplotlib import cm, colors

    from accordion.plots import figure

    fig = figure(figsize=(7, 5), dpi=120)
    ax = fig.add_subplot(projection="3d")
    Hf = np.nanmean(H[faces], axis=1) * 1e3
    Hf = np.where(np.isfinite(Hf), Hf, 0.0)
    lim = float(np.nanpercentile(np.abs(Hf), 98)) or 1.0
    norm = colors.Normalize(-lim, lim)
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    poly = Poly3DCollection(x[faces], facecolors=cm.coolwarm(norm(Hf)), edgecolor="none")
    ax.add_collection3d(poly)
    lo, hi = x.min(axis=0), x.max(axis=0)
    c, r = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo))
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    ax.set_title(title, fontsize=9)
    sm = cm.ScalarMappable(norm=norm, cmap="coolwarm")
    fig.colorbar(sm, ax=ax, shrink=0.6, label="mean curvature H (1/m)")
    fig.savefig(path, format="png")


def dumps_fold(obj: dict) -> str:
    """JSON text of a FOLD object."""
    return json.dumps(obj, allow_nan=False) if all(
        math.isfinite(v) for v in obj["edges_foldAngle"]) else json.dumps(obj)
