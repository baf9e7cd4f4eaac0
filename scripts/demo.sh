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
$BIN/python scripts/demo_report.py "$OUTDIR"
echo "demo report: $OUTDIR/report.md" >&2
