"""Segmentation methods compared: edge-scored multi-threshold ('multi', the default)
against a single global Otsu threshold ('otsu').

    .venv/bin/python benchmarks/photo_segmentation.py

24 varied generated photos (seed 3, 1200 x 900 px; backdrop, a table of
intermediate grey, gradient, vignetting, texture, noise, blur, JPEG, transparent
sheets).  Per method: IoU of the sheet mask against the true silhouette, the share
of photos analysed, refused, and answered wrongly (|dR|/R > 3%), the R error, and
the segmentation time.  Writes benchmarks/results/photo_segmentation.csv.
"""

from __future__ import annotations

import csv
import time
from pathlib import Path

import cv2
import numpy as np

from photo.analyze import PhotoOptions, analyze_photo
from photo.io import as_grey
from photo.segment import segment_sheet
from photo.synthetic import make_photo_case, varied_cases

OUT = Path(__file__).parent / "results"


def main():
    OUT.mkdir(exist_ok=True)
    cases = varied_cases(24, seed=3, size=(1200, 900))
    data = [make_photo_case(c) for c in cases]
    rows = []
    for method in ("multi", "otsu"):
        ious, errs, ts, ok, refused, wrong = [], [], [], 0, 0, 0
        for c, (img, tr) in zip(cases, data, strict=True):
            g = as_grey(img)
            t0 = time.perf_counter()
            sm = segment_sheet(g, method=method)
            ts.append(time.perf_counter() - t0)
            if sm:
                m = cv2.resize(sm.mask.astype(np.uint8), (g.shape[1], g.shape[0]),
                               interpolation=cv2.INTER_NEAREST).astype(bool)
                t = tr["sheet_mask"]
                ious.append((m & t).sum() / max((m | t).sum(), 1))
            else:
                ious.append(0.0)
            r = analyze_photo(g, PhotoOptions(N=c.N, w_mm=c.w_mm, segmentation=method))
            if r:
                e = abs(r.measurement.R / tr["R_px"] - 1)
                errs.append(e)
                if e > 0.03:
                    wrong += 1
                else:
                    ok += 1
            else:
                refused += 1
        row = dict(method=method, n=len(cases), median_iou=float(np.median(ious)), min_iou=float(np.min(ious)),
                   analysed_ok=ok, refused=refused, wrong=wrong,
                   median_R_err_pct=100 * float(np.median(errs)) if errs else float("nan"),
                   max_R_err_pct=100 * float(np.max(errs)) if errs else float("nan"),
                   median_seg_time_s=float(np.median(ts)))
        rows.append(row)
        print(row)
    with open(OUT / "photo_segmentation.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


if __name__ == "__main__":
    main()
