"""Writing the curvature map: ``curvature.ply`` (input vertex order) and ``curvature.png``.

``curvature.ply`` (``shared/CONVENTIONS.md``): binary little-endian PLY holding the input
vertices in input order, the input faces, float vertex properties ``mean_curvature``
(H = (k1 + k2)/2, 1/mm), ``gaussian_curvature`` (1/mm^2), ``k1``, ``k2`` (1/mm; NaN where a
vertex was discarded), ``trusted`` (uchar, 1 where the support is complete) and an RGB
colour map of H.
"""

from __future__ import annotations

import numpy as np

__all__ = ["curvature_colours", "ply_bytes", "render_curvature"]


def curvature_colours(H: np.ndarray, limit: float) -> np.ndarray:
    """RGB (uchar) of H on a diverging map over [-limit, limit]; grey for NaN.

    Parameters
    ----------
    H : (n,) float ndarray, 1/mm
    limit : float, 1/mm

    Returns
    -------
    (n, 3) uint8 ndarray
    """
    from matplotlib import colormaps

    H = np.asarray(H, float)
    lim = limit if limit > 0 and np.isfinite(limit) else 1.0
    x = np.clip((np.nan_to_num(H) / lim + 1) / 2, 0, 1)
    rgb = (colormaps["coolwarm"](x)[:, :3] * 255).round().astype(np.uint8)
    rgb[~np.isfinite(H)] = 128
    return rgb


def ply_bytes(vertices: np.ndarray, faces: np.ndarray | None, props: dict, rgb: np.ndarray) -> bytes:
    """A binary little-endian PLY with float vertex properties and colours.

    Parameters
    ----------
    vertices : (n, 3) float ndarray
    faces : (m, 3) int ndarray or None
    props : dict of str -> (n,) array
        float arrays are written as ``float``, uint8 arrays as ``uchar``.
    rgb : (n, 3) uint8 ndarray

    Returns
    -------
    bytes
    """
    V = np.asarray(vertices, float)
    n = len(V)
    fields = [("x", "<f4"), ("y", "<f4"), ("z", "<f4")]
    for name, arr in props.items():
        fields.append((name, "u1" if np.asarray(arr).dtype == np.uint8 else "<f4"))
    fields += [("red", "u1"), ("green", "u1"), ("blue", "u1")]
    rec = np.empty(n, dtype=fields)
    rec["x"], rec["y"], rec["z"] = V[:, 0], V[:, 1], V[:, 2]
    for name, arr in props.items():
        rec[name] = arr
    rec["red"], rec["green"], rec["blue"] = rgb[:, 0], rgb[:, 1], rgb[:, 2]
    header = ["ply", "format binary_little_endian 1.0", "comment creaselab analyze-scan",
              "comment mean_curvature is H = (k1+k2)/2 in 1/mm (MeshLab's APSS Mean is 2H)",
              f"element vertex {n}"]
    tname = {"<f4": "float", "u1": "uchar"}
    header += [f"property {tname[t]} {name}" for name, t in fields]
    m = 0 if faces is None else len(faces)
    header += [f"element face {m}", "property list uchar int vertex_indices", "end_header"]
    out = [("\n".join(header) + "\n").encode("ascii"), rec.tobytes()]
    if m:
        frec = np.empty(m, dtype=[("k", "u1"), ("v", "<i4", (3,))])
        frec["k"] = 3
        frec["v"] = np.asarray(faces)
        out.append(frec.tobytes())
    return b"".join(out)


def render_curvature(path, vertices: np.ndarray, faces: np.ndarray | None, H: np.ndarray, limit: float,
                     crease: np.ndarray | None = None, title: str = "") -> None:
    """Picture of the mean curvature seen along the scan's thinnest axis, with a colour bar
    in 1/mm and m^-1.

    Parameters
    ----------
    path : path
    vertices : (n, 3) float ndarray, mm
    faces : (m, 3) int ndarray or None
    H : (n,) float ndarray, 1/mm (NaN: not drawn)
    limit : float
        Colour range +-limit, 1/mm.
    crease : (k, 3) float ndarray, optional
        Drawn as a black line.
    """
    from matplotlib.colors import Normalize

    from accordion.plots import figure

    V = np.asarray(vertices, float)
    ok = np.all(np.isfinite(V), axis=1)
    c = V[ok].mean(axis=0)
    sub = V[ok][:: max(1, ok.sum() // 50000)] - c
    _, _, Vt = np.linalg.svd(sub, full_matrices=False)
    XY = (V - c) @ Vt[:2].T
    lim = limit if limit > 0 and np.isfinite(limit) else 1.0
    norm = Normalize(-lim, lim)
    fig = figure(figsize=(7.0, 5.2), dpi=130)
    ax = fig.add_subplot(111)
    if faces is not None and len(faces):
        F = np.asarray(faces)
        F = F[np.all(ok[F], axis=1)]
        hf = np.nanmean(np.where(np.isfinite(H[F]), H[F], np.nan), axis=1) if len(F) else np.zeros(0)
        good = np.isfinite(hf)
        F, hf = F[good], hf[good]
        step = max(1, len(F) // 150000)  # a 900 x 700 px picture shows no more
        art = ax.tripcolor(XY[:, 0], XY[:, 1], F[::step], facecolors=hf[::step], cmap="coolwarm",
                           norm=norm, shading="flat", rasterized=True)
    else:
        g = ok & np.isfinite(H)
        step = max(1, g.sum() // 200000)
        art = ax.scatter(XY[g, 0][::step], XY[g, 1][::step], c=H[g][::step], s=0.5, cmap="coolwarm",
                         norm=norm, rasterized=True)
    if crease is not None and len(crease):
        Cxy = (np.asarray(crease) - c) @ Vt[:2].T
        ax.plot(Cxy[:, 0], Cxy[:, 1], "k-", lw=1.2, label="central crease")
        ax.legend(loc="upper right", fontsize=8)
    ax.set_aspect("equal")
    ax.set_xlabel("mm")
    ax.set_ylabel("mm")
    ax.set_title(title or "APSS mean curvature H")
    cb = fig.colorbar(art, ax=ax, shrink=0.85, pad=0.14)  # room for the m^-1 axis on its left
    cb.set_label("H (1/mm)")
    sec = cb.ax.secondary_yaxis("left", functions=(lambda x: 1000 * x, lambda x: x / 1000))
    sec.set_ylabel("H (m$^{-1}$)")
    fig.tight_layout()
    fig.savefig(path, format="png")
