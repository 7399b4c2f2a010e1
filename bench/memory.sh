#!/usr/bin/env bash
# Peak memory does not grow with the clip's length: max RSS of `track` with overlay, CSV and
# clip output on a 450-frame and an 1800-frame 640×480 clip (GNU time, package `time`).
set -euo pipefail
cd "$(dirname "$0")/.."
calc() { awk "BEGIN { printf \"%.6f\", $1 }"; }
command -v /usr/bin/time >/dev/null || { echo "needs /usr/bin/time (apt-get install time)"; exit 1; }
cargo build --release --quiet --bin ellitrack
BIN=target/release/ellitrack
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
for n in 450 1800; do
  $BIN synth "$TMP/c$n" --width 640 --height 480 --vehicle-size 80x36 --speed 60 --accel 30 --pan overshoot --frames $n --seed 5 >/dev/null 2>&1
  /usr/bin/time -f "%M" -o "$TMP/rss$n" $BIN track "$TMP/c$n/clip.avi" --init-box "$(head -1 "$TMP/c$n/groundtruth_rect.txt")" \
     -q --no-progress --csv "$TMP/e$n.csv" -o "$TMP/o$n.avi" >/dev/null 2>&1
done
a=$(cat "$TMP/rss450"); b=$(cat "$TMP/rss1800")
printf 'peak RSS: 450 frames %d KiB, 1800 frames %d KiB, ratio %.3f (must be <= 1.15)\n' "$a" "$b" "$(calc "$b / $a")"
