"""Photo pipeline: time per megapixel and R error against working resolution.

    .venv/bin/python benchmarks/photo_speed_accuracy.py

1. Speed: load + analyze of a 12 MP (4000 x 3000) PNG side photo, median of 3 runs.
2. Accuracy against resolution: 10 varied cases rendered at 2400 x 1800 and
   downscaled (area averaging) to 100%, 71%, 50%, 35%, 25% of the side: median and
   max |R - R_true| / R_true and time per image.
Writes benchmarks/results/photo_speed_accuracy.{csv,png}.
"""

from __future__ import annotations

import csv
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from accordion.plots import figure
from photo.analyze import PhotoOptions, analyze_photo
from photo.io import as_grey, load_image
from photo.synthetic import PhotoCase, make_photo_case, varied_cases

OUT = Path(__file__).parent / "results"


def main():
    OUT.mkdir(exist_ok=True)
    rows = []
    case = PhotoCase(N=13, w_mm=14.3, arc_deg=85, R_over_l=2.2, width=4000, height=3000, noise=3, blur_px=1.5)
    img, truth = make_photo_case(case)
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "big.png"
        cv2.imwrite(str(p), img, [cv2.IMWRITE_PNG_COMPRESSION, 1])
        times, t_load = [], []
        for _ in range(3):
            t0 = time.perf_counter()
            ph = load_image(p)
            t1 = time.perf_counter()
            res = analyze_photo(ph.grey, PhotoOptions(N=13, w_mm=14.3))
            t2 = time.perf_counter()
            times.append(t2 - t0)
            t_load.append(t1 - t0)
    err12 = abs(res.measurement.R / truth["R_px"] - 1)
    print(f"12 MP: total {np.median(times):.2f} s (load {np.median(t_load):.2f} s), "
          f"{np.median(times) / 12:.3f} s/MP, R error {100 * err12:.3f}%  timings {res.timings}")
    rows.append(dict(kind="12MP", scale=1.0, megapixels=12.0, median_err_pct=100 * err12, max_err_pct=100 * err12,
                     median_time_s=float(np.median(times)), n=1))
    cases = varied_cases(10, seed=7, size=(2400, 1800), max_noise=4.0)
    rendered = [make_photo_case(c) for c in cases]
    for f in (1.0, 0.71, 0.5, 0.35, 0.25):
        errs, ts = [], []
        for c, (im, tr) in zip(cases, rendered, strict=True):
            g = as_grey(im)
            if f < 1:
                g = cv2.resize(g, (round(g.shape[1] * f), round(g.shape[0] * f)), interpolation=cv2.INTER_AREA)
            t0 = time.perf_counter()
            r = analyze_photo(g, PhotoOptions(N=c.N, w_mm=c.w_mm))
            ts.append(time.perf_counter() - t0)
            # truth at this scale: R_px scales with f (pixel centres: x' = (x + 0.5) f - 0.5)
            errs.append(abs(r.measurement.R / (tr["R_px"] * f) - 1) if r else np.nan)
        errs = np.array(errs)
        mp = 2400 * 1800 * f * f / 1e6
        rows.append(dict(kind="varied", scale=f, megapixels=mp, median_err_pct=100 * float(np.nanmedian(errs)),
                         max_err_pct=100 * float(np.nanmax(errs)), median_time_s=float(np.median(ts)),
                         n=int(np.isfinite(errs).sum())))
        print(f"scale {f:.2f} ({mp:.2f} MP): median err {rows[-1]['median_err_pct']:.3f}%, max "
              f"{rows[-1]['max_err_pct']:.3f}%, {rows[-1]['median_time_s']:.3f} s, {rows[-1]['n']}/10 analysed")
    with open(OUT / "photo_speed_accuracy.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    fig = figure(figsize=(10, 4), dpi=110)
    var = [r for r in rows if r["kind"] == "varied"]
    ax = fig.add_subplot(121)
    ax.plot([r["megapixels"] for r in var], [r["median_err_pct"] for r in var], "o-", label="median")
    ax.plot([r["megapixels"] for r in var], [r["max_err_pct"] for r in var], "s--", label="max")
    ax.set_xlabel("working resolution (MP)")
    ax.set_ylabel("|R - R_true| / R_true (%)")
    ax.set_yscale("log")
    ax.legend()
    ax.grid(alpha=0.3)
    ax = fig.add_subplot(122)
    ax.plot([r["megapixels"] for r in rows], [r["median_time_s"] for r in rows], "o")
    ax.set_xlabel("image size (MP)")
    ax.set_ylabel("analysis time (s)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.grid(alpha=0.3)
    ax.set_title("12 MP point includes loading the PNG", fontsize=8)
    fig.tight_layout()
    fig.savefig(OUT / "photo_speed_accuracy.png")


if __name__ == "__main__":
    main()
