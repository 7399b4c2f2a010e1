#!/usr/bin/env bash
# How the default detector bound sigma was set: the detector's per-axis centre error against
# ground truth, by target size, on synthetic clips of several vehicle sizes and (when the folder
# is there) OTB Car1, beside sigma = sigma_px + sigma_rel * side from the configuration.
#   bash bench/detector_error.sh [CONFIG.toml]
# Needs python3 (standard library only).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet --bin ellitrack
BIN=target/release/ellitrack
CFG=${1:-}
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
if [ -n "$CFG" ]; then $BIN config --check "$CFG" >/dev/null; fi
sigma() { # the effective filter.sigma_px / sigma_rel (CONFIG over the defaults)
  { $BIN config --print-default; [ -n "$CFG" ] && cat "$CFG"; } | python3 -c '
import sys
text = sys.stdin.read()
# the last [filter] value of each key wins (defaults first, then the file)
vals = {}
section = None
for line in text.splitlines():
    s = line.split("#")[0].strip()
    if s.startswith("["):
        section = s.strip("[]")
    elif "=" in s and section == "filter":
        k, v = (p.strip() for p in s.split("=", 1))
        vals[k] = v
print(vals["sigma_px"], vals["sigma_rel"])'
}
read -r SIGMA_PX SIGMA_REL < <(sigma)
PAIRS=()
run() { # NAME SYNTH-ARGS...
  local d=$TMP/$1; shift
  $BIN synth "$d" "$@" >/dev/null 2>&1
  $BIN track "$d/clip.avi" ${CFG:+--config "$CFG"} --init-box "$(head -1 "$d/groundtruth_rect.txt")" \
    --csv "$d/est.csv" -q --no-progress
  PAIRS+=("$d/groundtruth_rect.txt:$d/est.csv")
}
run tiny --seed 24 --vehicle-size 20x10
run small --seed 8 --vehicle-size 32x16
run default --seed 3
run noisy --seed 10 --noise 8 --exposure-drift 0.4
run posts --seed 11 --occluders 10 --parallax 1.3
run big --seed 9 --vehicle-size 90x40 --width 640 --height 360
run long --seed 26 --frames 1500
CAR1=../shared/data/otb-car1
if [ -f "$CAR1/car1.mp4" ]; then
  $BIN track "$CAR1/car1.mp4" ${CFG:+--config "$CFG"} --init-box "$(head -1 "$CAR1/groundtruth_rect.txt")" \
    --csv "$TMP/car1.csv" -q --no-progress
  echo "synthetic clips (exact ground truth):"
  python3 bench/detector_error.py "$SIGMA_PX" "$SIGMA_REL" "${PAIRS[@]}"
  echo
  echo "OTB Car1 (annotations are themselves ±1–2 px):"
  python3 bench/detector_error.py "$SIGMA_PX" "$SIGMA_REL" "$CAR1/groundtruth_rect.txt:$TMP/car1.csv"
else
  echo "synthetic clips (exact ground truth; $CAR1 not found, Car1 skipped):"
  python3 bench/detector_error.py "$SIGMA_PX" "$SIGMA_REL" "${PAIRS[@]}"
fi
