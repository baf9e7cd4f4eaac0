"""Peak memory of analyze-photo on a 50-megapixel photo (the README states the bound).

    .venv/bin/python benchmarks/photo_memory.py

Renders an 8200 x 6150 px (50.4 MP) 8-bit PNG side photo, runs the analyze-photo
command in a child process and reads its peak resident set size (getrusage).
Writes benchmarks/results/photo_memory.txt.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2

from photo.synthetic import PhotoCase, make_photo_case

OUT = Path(__file__).parent / "results"


def main():
    OUT.mkdir(exist_ok=True)
    case = PhotoCase(N=13, w_mm=14.3, arc_deg=85, R_over_l=2.2, width=8200, height=6150, noise=3, blur_px=2.0)
    img, truth = make_photo_case(case)
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "big50.png"
        cv2.imwrite(str(p), img, [cv2.IMWRITE_PNG_COMPRESSION, 1])
        del img
        t0 = time.perf_counter()
        # A small wrapper process runs the command, so that the peak RSS read is the
        # command's own (a child forked from this large process would report this
        # process's pages at fork time: 2.17 GiB measured that way).
        wrapper = ("import resource, subprocess, sys; r = subprocess.run(sys.argv[1:], capture_output=True, "
                   "text=True); sys.stdout.write(r.stdout); "
                   "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, file=sys.stderr)")
        res = subprocess.run([sys.executable, "-c", wrapper, sys.executable, "-m", "photo.cli", str(p), "--N", "13",
                              "--w-mm", "14.3", "--json"], capture_output=True, text=True)
        dt = time.perf_counter() - t0
    peak_gib = int(res.stderr.strip().splitlines()[-1]) / 2**20
    import json

    r = json.loads(res.stdout)
    err = abs(r["R_px"] / truth["R_px"] - 1) if r.get("R_px") else float("nan")
    text = (f"50.4 MP PNG (8200 x 6150): exit {res.returncode}, wall {dt:.1f} s (process start and PNG decoding "
            f"included), peak RSS {peak_gib:.2f} GiB, |dR|/R {100 * err:.3f}%\n")
    print(text, end="")
    (OUT / "photo_memory.txt").write_text(text)


if __name__ == "__main__":
    main()
