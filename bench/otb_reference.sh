#!/usr/bin/env bash
# OpenCV contrib trackers (CSRT, KCF, MOSSE, MIL, MedianFlow) one-pass on an OTB-style sequence,
# side by side with a decode-only pass in one run: AUC, precision@20, mean centre error, fps and
# fps / decode-only. Writes OUTDIR/<tracker>.csv in ellitrack's estimate CSV format and
# cross-checks the metrics with `ellitrack eval`. Installs opencv-contrib-python-headless in a
# venv under target/ the first time (PyPI).
#   bash bench/otb_reference.sh [CLIP] [GT] [OUTDIR]
# Defaults: ../shared/data/otb-car1/car1.mp4, its groundtruth_rect.txt, target/otb-reference.
set -euo pipefail
cd "$(dirname "$0")/.."
CLIP=${1:-../shared/data/otb-car1/car1.mp4}
GT=${2:-$(dirname "$CLIP")/groundtruth_rect.txt}
OUT=${3:-target/otb-reference}
VENV=target/bench-venv-contrib
if [ ! -x "$VENV/bin/python" ]; then
  python3 -m venv "$VENV"
  "$VENV/bin/pip" install --quiet opencv-contrib-python-headless==5.1.0.95 numpy
fi
"$VENV/bin/python" bench/otb_reference.py "$CLIP" "$GT" "$OUT"

cargo build --release --quiet --bin ellitrack --example floor
# ellitrack itself, timed beside its own decode-only floor (the same FFmpeg build).
calc() { awk "BEGIN { printf \"%.3f\", $1 }"; }
secs() { local t0 t1; t0=$(date +%s.%N); "$@" >/dev/null 2>&1; t1=$(date +%s.%N); calc "$t1 - $t0"; }
T_DEC=$(secs target/release/examples/floor decode "$CLIP")
T_TRK=$(secs target/release/ellitrack track "$CLIP" --init-box "$(head -1 "$GT")" --csv "$OUT/ellitrack.csv" -q --no-progress)
echo
echo "ellitrack: decode-only $T_DEC s, decode+track $T_TRK s: track / decode-only = $(calc "$T_DEC / $T_TRK")"
echo
echo "ellitrack eval on the same CSVs"
printf '%-11s %6s %6s %9s\n' tracker AUC P@20 'mean err'
for f in "$OUT"/*.csv; do
  target/release/ellitrack eval --gt "$GT" --est "$f" --json | "$VENV/bin/python" -c \
    'import json, sys; m = json.load(sys.stdin); print("%-11s %6.3f %6.3f %9.2f" % (sys.argv[1], m["success_auc"], m["precision_20px"], m["mean_centre_error_px"] or float("nan")))' \
    "$(basename "$f" .csv)"
done
