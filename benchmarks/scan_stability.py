"""Stability map of APSS: error vs noise and filter scale, inside / near holes and boundaries.

Open cylinder patch (R = 50 mm, 180 deg x 150 mm, 40k vertices) with two holes (radius 6
and 10 mm) cut out; noise along the normals 0-0.5% of R; filter scales 2-14.  For each
cell: median and 90th percentile relative error of H on the vertices the tool trusts, and
on the vertices it flags (near the boundary or a hole), and the flagged fraction.  A cell
"fails" when its 90th percentile error exceeds 10%.

The second part runs the crease extraction on generated accordion scans with growing noise
and records whether the tool measured R (and how well) or refused (exit 3).

    python benchmarks/scan_stability.py

Writes benchmarks/results/scan_stability.{md,png}.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from accordion.measure import measure_crease
from scan.apss import apss_curvature
from scan.crease import extract_crease
from scan.io import RawScan, clean_scan
from scan.surfaces import AnalyticSurface, cylinder
from scan.synthetic import accordion_scan
from scan.trust import trusted_mask

OUT = Path(__file__).parent / "results"
SCALES = [2, 3, 5, 7, 10, 14]
NOISES = [0.0, 0.001, 0.002, 0.005]
FAIL = 0.10


def holed_cylinder(noise, rng):
    S = cylinder(R=50.0, n=40000, noise=noise * 50.0, rng=rng)
    ang = np.arctan2(S.vertices[:, 1], S.vertices[:, 0])
    s = 50.0 * ang
    z = S.vertices[:, 2]
    keep = ((s - 20) ** 2 + (z - 20) ** 2 > 36) & ((s + 25) ** 2 + (z + 30) ** 2 > 100)
    new = np.full(len(keep), -1)
    new[keep] = np.arange(keep.sum())
    F = S.faces[np.all(keep[S.faces], axis=1)]
    return AnalyticSurface(S.vertices[keep], new[F], S.normals[keep], S.H[keep], S.K[keep], S.k1[keep],
                           S.k2[keep], S.boundary_distance[keep], "holed cylinder")


def main():
    OUT.mkdir(exist_ok=True)
    rows = []
    grid_t = np.full((len(NOISES), len(SCALES)), np.nan)
    grid_u = np.full_like(grid_t, np.nan)
    for i, z in enumerate(NOISES):
        S = holed_cylinder(z, np.random.default_rng(0))
        for j, s in enumerate(SCALES):
            c = apss_curvature(S.vertices, S.normals, filter_scale=s)
            t = trusted_mask(S.vertices, S.faces, c)
            e = np.abs(c.mean - S.H) / S.H
            et, eu = e[t], e[~t & np.isfinite(e)]
            grid_t[i, j] = np.percentile(et, 90) if len(et) else np.nan
            grid_u[i, j] = np.percentile(eu, 90) if len(eu) else np.nan
            rows.append((z, s, float(np.median(et)), grid_t[i, j], float(np.median(eu)), grid_u[i, j],
                         float(1 - t.mean())))
            print(rows[-1], flush=True)

    acc = []
    for noise in (0.0, 0.1, 0.2, 0.3, 0.5, 0.8):
        for fs in (10, 2):
            A = accordion_scan(noise=noise, rng=np.random.default_rng(7))
            C = clean_scan(RawScan(A.vertices, A.faces))
            c = apss_curvature(C.vertices, C.normals, filter_scale=fs)
            t = trusted_mask(C.vertices, C.faces, c)
            tr = extract_crease(C.vertices, c.mean, c.normal, c.support, trusted=t, expected_length=100.0)
            if tr:
                from scipy.spatial import cKDTree

                m = measure_crease(tr.points, N=A.N, w=A.w, towards=-tr.up)
                d = cKDTree(A.crease).query(tr.points)[0].max()
                acc.append((noise, fs, "measured", f"{100 * (m.R / A.R - 1):+.2f}%", f"{d:.3f}", ""))
            else:
                acc.append((noise, fs, "refused (exit 3)", "-", "-", tr.message))
            print(acc[-1], flush=True)

    from accordion.plots import figure

    fig = figure(figsize=(10, 3.8), dpi=120)
    panels = ((grid_t, "trusted vertices"), (grid_u, "flagged vertices (boundary, holes)"))
    for k, (g, title) in enumerate(panels):
        ax = fig.add_subplot(1, 2, k + 1)
        im = ax.imshow(np.log10(g), origin="lower", cmap="viridis", vmin=-4, vmax=1, aspect="auto")
        for i in range(len(NOISES)):
            for j in range(len(SCALES)):
                label = ("FAIL\n" if g[i, j] > FAIL else "") + f"{g[i, j]:.2g}"
                ax.text(j, i, label, ha="center", va="center", fontsize=6,
                        color="w" if g[i, j] < 0.1 else "k")
        ax.set_xticks(range(len(SCALES)), [str(s) for s in SCALES])
        ax.set_yticks(range(len(NOISES)), [f"{100 * z:g}%" for z in NOISES])
        ax.set_xlabel("filter scale")
        ax.set_ylabel("normal noise (% R)")
        ax.set_title(f"p90 rel. error of H, {title}", fontsize=9)
        fig.colorbar(im, ax=ax, label="log10 p90 error")
    fig.tight_layout()
    fig.savefig(OUT / "scan_stability.png")

    md = ["# APSS stability map", "", __doc__.split("\n\n")[1], "", "![map](scan_stability.png)", "",
          "| noise (% R) | s | trusted: median / p90 err H | flagged: median / p90 err H "
          "| flagged fraction |",
          "|---|---|---|---|---|"]
    for z, s, mt, pt, mu, pu, fr in rows:
        mark = " **FAIL**" if pt > FAIL else ""
        md.append(f"| {100 * z:g} | {s} | {mt:.2e} / {pt:.2e}{mark} | {mu:.2e} / {pu:.2e} "
                  f"| {100 * fr:.0f}% |")
    md += ["", "## Crease extraction under noise (generated accordion, R = 60 mm, spacing 0.4 mm)", "",
           "| noise (mm, per axis) | s | result | R error | max distance to true crease (mm) | message |",
           "|---|---|---|---|---|---|"]
    md += [f"| {a} | {b} | {c} | {d} | {e} | {f} |" for a, b, c, d, e, f in acc]
    (OUT / "scan_stability.md").write_text("\n".join(md) + "\n")


if __name__ == "__main__":
    main()
