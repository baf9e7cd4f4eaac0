"""Accuracy of scan.apss on analytic surfaces -> docs/scan_accuracy.md.

Sphere (R = 50), open cylinder patch (R = 50, 180 deg x 150 mm), torus (R = 50, r = 20),
saddle z = (x^2 - y^2)/100 on [-40, 40]^2; 20k, 100k and 1M vertices; noise along the
normals of 0, 0.1% and 0.5% of the radius (r for the torus, the 50 mm radius of
curvature at the saddle point for the saddle); filter scale 10.  Errors |est - exact| are
divided by max|k1| (max|k1|^2 for K) and taken over the trusted vertices (a full support
away from any open boundary).  1M-vertex rows use ``eval_spacing=0.25`` (APSS at ~1/6
of the vertices, interpolated elsewhere) to keep the run short; the 100k rows give both.

    python benchmarks/scan_accuracy.py [--no-1m]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from scan.apss import apss_curvature
from scan.surfaces import cylinder, saddle, sphere, torus
from scan.trust import trusted_mask

DOC = Path(__file__).resolve().parents[1] / "docs" / "scan_accuracy.md"

SURFACES = {
    "sphere": (lambda n, z, rng: sphere(R=50.0, n=n, noise=z * 50.0, rng=rng)),
    "cylinder": (lambda n, z, rng: cylinder(R=50.0, n=n, noise=z * 50.0, rng=rng)),
    "torus": (lambda n, z, rng: torus(R=50.0, r=20.0, n=n, noise=z * 20.0, rng=rng)),
    "saddle": (lambda n, z, rng: saddle(a=50.0, n=n, noise=z * 50.0, rng=rng)),
}


def measure(name, n, z, es):
    S = SURFACES[name](n, z, np.random.default_rng(0))
    t = time.perf_counter()
    c = apss_curvature(S.vertices, S.normals, filter_scale=10, eval_spacing=es)
    dt = time.perf_counter() - t
    tr = trusted_mask(S.vertices, S.faces, c)
    k = np.abs(S.k1).max()
    out = {"n": len(S.vertices), "noise": z, "seconds": dt, "trusted": float(tr.mean()), "es": es}
    for key, est, ex, sc in (("H", c.mean, S.H, k), ("K", c.gaussian, S.K, k * k),
                             ("k1", c.k1, S.k1, k), ("k2", c.k2, S.k2, k)):
        e = np.abs(est - ex)[tr] / sc
        out[key] = (float(np.median(e)), float(np.percentile(e, 90)))
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--no-1m", action="store_true")
    args = ap.parse_args()
    warm = sphere(n=3000)
    apss_curvature(warm.vertices, warm.normals)
    lines = []
    for name in SURFACES:
        lines += [f"\n### {name}\n", "| vertices | noise (% radius) | mode | trusted | median / p90 err H | "
                  "median / p90 err K | median / p90 err k1 | median / p90 err k2 | seconds |",
                  "|---" * 9 + "|"]
        configs = [(20_000, None), (100_000, None), (100_000, 0.25)]
        if not args.no_1m:
            configs.append((1_000_000, 0.25))
        for n, es in configs:
            for z in (0.0, 0.001, 0.005):
                r = measure(name, n, z, es)
                mode = "every vertex" if es is None else f"eval_spacing {es}"
                cells = " | ".join(f"{r[k][0]:.2e} / {r[k][1]:.2e}" for k in ("H", "K", "k1", "k2"))
                lines.append(f"| {r['n']} | {100 * z:g} | {mode} | {100 * r['trusted']:.0f}% | {cells} | "
                             f"{r['seconds']:.1f} |")
                print(lines[-1], flush=True)
    text = DOC.read_text() if DOC.exists() else ""
    marker = "<!-- tables: benchmarks/scan_accuracy.py -->"
    head = text.split(marker)[0] if marker in text else text
    DOC.write_text(head.rstrip() + "\n\n" + marker + "\n" + "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
