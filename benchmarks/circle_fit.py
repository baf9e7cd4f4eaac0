"""Accuracy against time of the circle fits, short arcs included.

Points on an arc of R = 300 (px), 200 points, isotropic Gaussian noise sigma = 0.5
and 2 px, with and without 10% one-sided radial outliers (10-60 px); 100 seeded
trials per cell.  For each method: median |R_fit - R|/R and the median time per
fit.  Writes benchmarks/results/circle_fit.csv and circle_fit.png.

    .venv/bin/python benchmarks/circle_fit.py [--trials 100]
"""

from __future__ import annotations

import argparse
import csv
import time
import warnings
from pathlib import Path

import numpy as np

from accordion.circle import fit_circle
from accordion.plots import figure
from accordion.synthetic import arc_points

R = 300.0
ARCS = [10, 20, 45, 90, 180, 360]
NOISES = [0.5, 2.0]
OUT = Path(__file__).parent / "results"


def skimage_circle(P):
    """scikit-image's CircleModel (Kasa), for reference."""
    from skimage.measure import CircleModel

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = CircleModel()
        ok = m.estimate(P)
    return m.params[2] if ok else np.nan


METHODS = {
    "kasa": lambda P: fit_circle(P, "kasa").radius,
    "pratt": lambda P: fit_circle(P, "pratt").radius,
    "taubin": lambda P: fit_circle(P, "taubin").radius,
    "hyper": lambda P: fit_circle(P, "hyper").radius,
    "geometric (LM, Hyper start)": lambda P: fit_circle(P).radius,
    "geometric + RANSAC (LMedS)": lambda P: fit_circle(P, robust="ransac").radius,
    "geometric + Cauchy": lambda P: fit_circle(P, robust="cauchy").radius,
    "skimage CircleModel": skimage_circle,
}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--trials", type=int, default=100)
    args = ap.parse_args()
    OUT.mkdir(exist_ok=True)
    rows = []
    for outl in (0.0, 0.1):
        for noise in NOISES:
            for arc in ARCS:
                rng = np.random.default_rng(int(arc * 10 + noise * 100 + outl * 1000))
                sets = [arc_points(R, arc, 200, noise=noise, outlier_fraction=outl,
                                   rng=rng, start_deg=rng.uniform(0, 360))[0] for _ in range(args.trials)]
                for name, f in METHODS.items():
                    errs, times = [], []
                    for P in sets:
                        t0 = time.perf_counter()
                        r = f(P)
                        times.append(time.perf_counter() - t0)
                        errs.append(abs(r - R) / R if np.isfinite(r) else np.inf)
                    rows.append(dict(method=name, outliers=outl, noise_px=noise, arc_deg=arc,
                                     median_rel_err_pct=100 * float(np.median(errs)),
                                     p90_rel_err_pct=100 * float(np.quantile(errs, 0.9)),
                                     median_time_ms=1e3 * float(np.median(times))))
                    print(f"{name:30s} out={outl:.1f} s={noise} arc={arc:3d}: "
                          f"{rows[-1]['median_rel_err_pct']:8.3f}%  {rows[-1]['median_time_ms']:.3f} ms")
    with open(OUT / "circle_fit.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    plot(rows)


def plot(rows):
    fig = figure(figsize=(12, 7.5), dpi=110)
    names = list(METHODS)
    colors = {n: f"C{i}" for i, n in enumerate(names)}
    for j, outl in enumerate((0.0, 0.1)):
        for i, noise in enumerate(NOISES):
            ax = fig.add_subplot(2, 2, 1 + 2 * j + i)
            for n in names:
                sel = [r for r in rows
                       if r["method"] == n and r["noise_px"] == noise and r["outliers"] == outl]
                ax.plot([r["arc_deg"] for r in sel], [max(r["median_rel_err_pct"], 1e-4) for r in sel],
                        "o-", color=colors[n], label=n, ms=3)
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xticks(ARCS)
            ax.set_xticklabels([str(a) for a in ARCS])
            ax.set_xlabel("subtended arc (deg)")
            ax.set_ylabel("median |R - R_true| / R (%)")
            ax.set_title(f"sigma = {noise} px, {'10% outliers' if outl else 'no outliers'} (R = 300 px)",
                         fontsize=9)
            ax.grid(True, which="both", alpha=0.3)
            if j == 0 and i == 0:
                ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(OUT / "circle_fit.png")
    # accuracy against time, 45 deg arcs, sigma 0.5 px
    fig = figure(figsize=(7, 4.5), dpi=110)
    ax = fig.add_subplot(111)
    for n in names:
        for outl, mk in ((0.0, "o"), (0.1, "s")):
            sel = [r for r in rows if r["method"] == n and r["noise_px"] == 0.5 and r["outliers"] == outl
                   and r["arc_deg"] == 45]
            if sel:
                ax.plot(sel[0]["median_time_ms"], max(sel[0]["median_rel_err_pct"], 1e-4), mk,
                        color=colors[n], label=f"{n}{' (10% outliers)' if outl else ''}")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("median time per fit (ms), 200 points")
    ax.set_ylabel("median relative error of R (%)")
    ax.set_title("45 deg arc, sigma = 0.5 px: accuracy against time", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=6, ncol=2)
    fig.tight_layout()
    fig.savefig(OUT / "circle_fit_time.png")


if __name__ == "__main__":
    main()
