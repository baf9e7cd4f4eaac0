"""Speed and accuracy of scan.apss against pymeshlab's APSS, side by side.

Torus (R = 50 mm, r = 20 mm) with normal noise 0.1 mm (0.5% of r), 100k and 1M vertices,
filter scale 10: pymeshlab "Colorize curvature (APSS)" (Mean/2), ours evaluating every
vertex, and ours with ``eval_spacing`` (APSS at one vertex per voxel of 0.25 supports,
interpolated elsewhere).  At 100k the speed/accuracy chart sweeps filter scales 2-14 (the
neighbour count grows as s^2).  Errors are relative to the largest |k|; wall-clock seconds
on this machine (2 cores, shared); every time is the fastest of 3 runs of that method (at
1M vertices: 1 per pymeshlab setting, 2 of ours), because one run's time varies by up to
1.7x with the shared machine's load.  pymeshlab runs in processes of its own, with one
OpenMP thread and with its default (two here), and its faster setting counts (neither is
consistently faster: at 100k / s = 10 one thread took 4.3-4.7 s and two 11.5-18 s, at
s = 2 1.27 against 0.48 s); ours uses both cores.

    python benchmarks/scan_apss.py            # 100k sweep + 1M
    python benchmarks/scan_apss.py --quick    # 100k sweep only

Writes benchmarks/results/scan_apss.{json,md,png}.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

from scan.apss import apss_curvature
from scan.surfaces import torus

OUT = Path(__file__).parent / "results"
FAST = 0.25


def meshlab(S, s):
    """pymeshlab's APSS Mean / 2, its wall time (the filter only) and the normals it used."""
    import pymeshlab

    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=S.vertices, face_matrix=S.faces.astype(np.int32)))
    ms.compute_normal_per_vertex()  # the normals the filter uses anyway
    normals = ms.current_mesh().vertex_normal_matrix().copy()
    t = time.perf_counter()
    ms.apply_filter("compute_curvature_and_color_apss_per_vertex", filterscale=float(s), curvaturetype="Mean")
    dt = time.perf_counter() - t
    return ms.current_mesh().vertex_scalar_array() / 2, dt, normals


def errors(H, S):
    e = np.abs(H - S.H) / np.abs(S.k1).max()
    return float(np.nanmedian(e)), float(np.nanpercentile(e, 90))


def row(name, n, s, dt, H, S, extra=None):
    med, p90 = errors(H, S)
    r = {"method": name, "n": n, "filter_scale": s, "seconds": dt, "vertices_per_s": n / dt,
         "median_rel_err_H": med, "p90_rel_err_H": p90}
    r.update(extra or {})
    print(json.dumps(r), flush=True)
    return r


def _meshlab_runs(V, F, s, repeats):
    """pymeshlab ``repeats`` times in this (fresh) process: (H of the last run, the times,
    normals)."""
    from types import SimpleNamespace

    S = SimpleNamespace(vertices=V, faces=F)
    times = []
    for _ in range(repeats):
        Hm, dt, normals = meshlab(S, s)
        times.append(dt)
    return Hm, times, normals


#: pymeshlab's OpenMP thread counts tried (None: its default, both cores)
MESHLAB_THREADS = ("1", None)


def meshlab_isolated(S, s, repeats):
    """pymeshlab timed in spawned processes of its own, once with one OpenMP thread and once
    with its default (both cores); its fastest time counts.  Its APSS filter is
    OpenMP-parallel and its time on this 2-core machine depends on the thread count in no
    consistent direction (measured 2026-12-12, 100k vertices: s = 10 4.3-4.7 s with one
    thread against 11.5-18 s with two, s = 2 1.27 s against 0.48 s); after our numba
    (OpenMP) loops in the same process it also varied up to 3x.  -> (H, times of every run,
    normals, thread setting of the fastest run)."""
    import multiprocessing as mp

    best = None
    times = []
    old = os.environ.get("OMP_NUM_THREADS")
    try:
        for threads in MESHLAB_THREADS:
            if threads is None:
                os.environ.pop("OMP_NUM_THREADS", None)
            else:
                os.environ["OMP_NUM_THREADS"] = threads  # inherited by the spawned process only
            with mp.get_context("spawn").Pool(1) as pool:
                Hm, tm, normals = pool.apply(_meshlab_runs, (S.vertices, S.faces, s, repeats))
            times += tm
            if best is None or min(tm) < best[0]:
                best = (min(tm), Hm, normals, threads or "default")
    finally:
        os.environ.pop("OMP_NUM_THREADS", None)
        if old is not None:
            os.environ["OMP_NUM_THREADS"] = old
    return best[1], times, best[2], best[3]


def bench(n, scales, rows, repeats, meshlab_repeats):
    S = torus(n=n, noise=0.1, rng=np.random.default_rng(0))
    for s in scales:
        Hm, tm, normals, threads = meshlab_isolated(S, s, meshlab_repeats)
        dtm = min(tm)
        rows.append(row("pymeshlab", len(S.vertices), s, dtm, Hm, S, {"runs_s": tm, "omp_threads": threads}))
        for name, es in (("ours (every vertex)", None), (f"ours (eval_spacing {FAST})", FAST)):
            times = []
            for _ in range(repeats):
                t = time.perf_counter()
                c = apss_curvature(S.vertices, normals, filter_scale=s, eval_spacing=es)
                times.append(time.perf_counter() - t)
            d = np.abs(c.mean - Hm) / np.abs(Hm)
            rows.append(row(name, len(S.vertices), s, min(times), c.mean, S, {
                "runs_s": times,
                "median_neighbours": float(np.median(c.n_neighbours)),
                "evaluated_fraction": float(c.evaluated.mean()),
                "median_rel_diff_vs_meshlab": float(np.median(d)),
                "speedup_vs_meshlab": dtm / min(times),
            }))


def chart(rows, path):
    from accordion.plots import figure

    fig = figure(figsize=(7, 4.6), dpi=120)
    ax = fig.add_subplot(111)
    series = (("pymeshlab", "s-"), ("ours (every vertex)", "o-"), (f"ours (eval_spacing {FAST})", "^-"))
    for name, mk in series:
        rr = [r for r in rows if r["method"] == name and r["n"] < 500_000]
        rr.sort(key=lambda r: r["filter_scale"])
        if not rr:
            continue
        x = [r["seconds"] for r in rr]
        y = [r["median_rel_err_H"] for r in rr]
        ax.loglog(x, y, mk, label=name)
        for r in rr:
            lab = f"s={r['filter_scale']:g}"
            if "median_neighbours" in r and name.startswith("ours (every"):
                lab += f" ({r['median_neighbours']:.0f} nb)"
            ax.annotate(lab, (r["seconds"], r["median_rel_err_H"]), fontsize=7, xytext=(3, 3),
                        textcoords="offset points")
    ax.set_xlabel("wall-clock seconds (100k vertices)")
    ax.set_ylabel("median |H - H_exact| / max|k|")
    ax.set_title("APSS on a noisy torus: speed vs accuracy over filter scale")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)


def table(rows):
    lines = ["| method | vertices | s | seconds | vertices/s | median err H | p90 err H | "
             "median rel. diff vs MeshLab | speed-up vs MeshLab |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(
            f"| {r['method']} | {r['n']} | {r['filter_scale']:g} | {r['seconds']:.2f} | "
            f"{r['vertices_per_s']:.3g} | {r['median_rel_err_H']:.4f} | {r['p90_rel_err_H']:.4f} | "
            + (f"{r['median_rel_diff_vs_meshlab']:.2e} | {r['speedup_vs_meshlab']:.1f}x |"
               if "speedup_vs_meshlab" in r else "- | 1x |"))
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    OUT.mkdir(exist_ok=True)
    warm = torus(n=3000)
    apss_curvature(warm.vertices, warm.normals)  # numba compile outside the timings
    rows = []
    bench(100_000, [2, 5, 10, 14], rows, 3, 3)
    if not args.quick:
        bench(1_000_000, [10], rows, 2, 1)
    meta = {"machine": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
            "note": "shared 2-core machine; pymeshlab single-threaded, ours numba prange on all cores"}
    (OUT / "scan_apss.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=1))
    (OUT / "scan_apss.md").write_text(
        "# APSS speed and accuracy vs pymeshlab\n\n" + __doc__.split("\n\n")[1] + "\n\n" + table(rows) + "\n")
    chart(rows, OUT / "scan_apss.png")


if __name__ == "__main__":
    main()
