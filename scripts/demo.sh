#!/usr/bin/env bash
# `make demo`: run creaselab's pipelines on sample_data/ and write out/demo/.
# Each pipeline issue extends this script with its command.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=.venv/bin
OUTDIR=out/demo
mkdir -p "$OUTDIR"
echo "== measure-crease on sample_data/crease_N13_ideal.csv (synthetic)" >&2
towards=$($BIN/python -c "import json;t=json.load(open('sample_data/crease_N13_ideal.truth.json'))['towards_free_edges'];print(','.join(map(str,t)))")
$BIN/measure-crease sample_data/crease_N13_ideal.csv --N 13 --w-mm 14.3 --towards="$towards" \
  --out "$OUTDIR/measure-crease" --json > "$OUTDIR/measure-crease.json"
$BIN/python scripts/demo_report.py "$OUTDIR"
echo "== analyze-scan on a generated accordion scan (synthetic)" >&2
$BIN/python scripts/demo_scan.py "$OUTDIR"
echo "demo report: $OUTDIR/report.md" >&2
