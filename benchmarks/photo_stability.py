"""Stability map of analyze-photo: R error over noise x blur (and working resolution),
with the cells where the tool refuses (exit 3) marked.

    .venv/bin/python benchmarks/photo_stability.py

One pattern (N = 13, w = 14.3 mm, arc 80 deg, R/l = 2), rendered at 1200 x 900 and
at 600 x 450 px, noise sigma 0-64 grey levels (contrast ~150), blur sigma 0.5-24 px.
A cell is 'ok' (|dR|/R <= 3%), 'refused' (the tool said why), or 'WRONG' (an answer
off by more than 3%: the failure the refusals must prevent).  Writes
benchmarks/results/photo_stability.{csv,png}.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from accordion.plots import figure
from photo.analyze import PhotoOptions, analyze_photo
from photo.io import as_grey
from photo.synthetic import PhotoCase, make_photo_case

OUT = Path(__file__).parent / "results"
NOISES = [0.0, 4.0, 8.0, 16.0, 32.0, 64.0]
BLURS = [0.5, 2.0, 4.0, 8.0, 16.0, 24.0]
SIZES = [(1200, 900), (600, 450)]


def main():
    OUT.mkdir(exist_ok=True)
    rows = []
    for W, H in SIZES:
        for nz in NOISES:
            for bl in BLURS:
                case = PhotoCase(N=13, w_mm=14.3, arc_deg=80, R_over_l=2.0, width=W, height=H, noise=nz,
                                 blur_px=bl, seed=int(nz * 10 + bl * 100 + W))
                img, truth = make_photo_case(case)
                res = analyze_photo(as_grey(img), PhotoOptions(N=13, w_mm=14.3))
                if res:
                    err = abs(res.measurement.R / truth["R_px"] - 1)
                    status = "ok" if err <= 0.03 else "WRONG"
                    msg = ""
                else:
                    err, status, msg = float("nan"), "refused", res.message
                rows.append(dict(width=W, height=H, noise=nz, blur_px=bl, rel_err_pct=100 * err, status=status,
                                 message=msg))
                print(f"{W}x{H} noise={nz:5.1f} blur={bl:5.1f}: {status:8s} "
                      f"{'' if status == 'refused' else f'{100 * err:.3f}%'} {msg[:70]}")
    with open(OUT / "photo_stability.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    fig = figure(figsize=(11, 4.5), dpi=110)
    for k, (W, H) in enumerate(SIZES):
        ax = fig.add_subplot(1, 2, k + 1)
        grid = np.full((len(NOISES), len(BLURS)), np.nan)
        for r in rows:
            if r["width"] == W:
                i, j = NOISES.index(r["noise"]), BLURS.index(r["blur_px"])
                grid[i, j] = r["rel_err_pct"]
                lab = {"ok": f"{r['rel_err_pct']:.2f}", "refused": "exit 3", "WRONG": "WRONG"}[r["status"]]
                ax.text(j, i, lab, ha="center", va="center", fontsize=7,
                        color="red" if r["status"] == "WRONG" else "k")
        im = ax.imshow(np.log10(np.maximum(grid, 1e-3)), origin="lower", cmap="viridis", vmin=-3, vmax=1)
        ax.set_xticks(range(len(BLURS)))
        ax.set_xticklabels([str(b) for b in BLURS])
        ax.set_yticks(range(len(NOISES)))
        ax.set_yticklabels([str(n) for n in NOISES])
        ax.set_xlabel("blur sigma (px)")
        ax.set_ylabel("noise sigma (grey levels, contrast ~150)")
        ax.set_title(f"{W} x {H} px: |dR|/R in % (blank: refused)", fontsize=9)
        fig.colorbar(im, ax=ax, label="log10 |dR|/R (%)")
    fig.tight_layout()
    fig.savefig(OUT / "photo_stability.png")


if __name__ == "__main__":
    main()
