#!/usr/bin/env bash
# `make demo`: run creaselab's pipelines on sample_data/ (all SYNTHETIC) and write out/demo/.
# Each pipeline issue extends this script with its command.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=.venv/bin
OUTDIR=out/demo
mkdir -p "$OUTDIR"
echo "== measure-crease on sample_data/crease_N13_ideal.csv" >&2
towards=$($BIN/python -c "import json;t=json.load(open('sample_data/crease_N13_ideal.truth.json'))['towards_free_edges'];print(','.join(map(str,t)))")
$BIN/measure-crease sample_data/crease_N13_ideal.csv --N 13 --w-mm 14.3 --towards="$towards" \
  --out "$OUTDIR/measure-crease" --json > "$OUTDIR/measure-crease.json"
echo "== analyze-photo on the sample photos" >&2
$BIN/analyze-photo sample_data/photo_arch_N13_checkerboard.png --N 13 --w-mm 14.3 --checkerboard 6x4:8 \
  --out "$OUTDIR/photo_arch" --json > "$OUTDIR/photo_arch.json"
$BIN/analyze-photo sample_data/photo_bowl_N9_rolled.jpg --N 9 --w-mm 20 --out "$OUTDIR/photo_bowl" --json \
  > "$OUTDIR/photo_bowl.json"
$BIN/analyze-photo sample_data/photo_noisy_N19.png --N 19 --w-mm 10 --out "$OUTDIR/photo_noisy" --json \
  > "$OUTDIR/photo_noisy.json"
$BIN/analyze-photo sample_data/photo_sim_N7_l80.png --N 7 --w-mm 14.3 --out "$OUTDIR/photo_sim" --json \
  > "$OUTDIR/photo_sim.json"
echo "== compare-accordion: the photo of a simulated state against that simulation" >&2
$BIN/compare-accordion sample_data/photo_sim_N7_l80.png \
  --sim sample_data/sim_N7_l80/result.json --out "$OUTDIR/compare" --json > "$OUTDIR/compare.json"
cp "$OUTDIR/compare/report.html" "$OUTDIR/report.html"
$BIN/python scripts/demo_report.py "$OUTDIR"
echo "== analyze-scan on a generated accordion scan (synthetic)" >&2
$BIN/python scripts/demo_scan.py "$OUTDIR"
echo "demo reports: $OUTDIR/report.html (comparison), $OUTDIR/report.md (accuracy on the samples)" >&2
