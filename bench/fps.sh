#!/usr/bin/env bash
# Throughput of ellitrack against its floors, side by side on one clip in one run, as ratios
# (these machines are shared and noisy: compare within a run, not across runs).
#   bash bench/fps.sh [CLIP] [INIT_BOX] [ROUNDS]
# Defaults: the demo clip and its first ground-truth box, 3 rounds (the median is reported).
set -euo pipefail
cd "$(dirname "$0")/.."
calc() { awk "BEGIN { printf \"%.6f\", $1 }"; }
cargo build --release --quiet --bin ellitrack --example floor
BIN=target/release/ellitrack
FLOOR=target/release/examples/floor
CLIP=${1:-assets/demo/clip.mp4}
BOX=${2:-$(head -1 assets/demo/groundtruth_rect.txt)}
ROUNDS=${3:-3}
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT

secs() { local t0 t1; t0=$(date +%s.%N); "$@" >/dev/null 2>&1; t1=$(date +%s.%N); calc "$t1 - $t0"; }
declare -A T
for r in $(seq "$ROUNDS"); do
  T[decode]+="$(secs $FLOOR decode "$CLIP") "
  T[track]+="$(secs $BIN track "$CLIP" --init-box "$BOX" -q --no-progress) "
  T[track_csv]+="$(secs $BIN track "$CLIP" --init-box "$BOX" -q --no-progress --csv "$TMP/e.csv") "
  T[transcode]+="$(secs $FLOOR transcode "$CLIP" "$TMP/floor.mp4") "
  T[track_clip]+="$(secs $BIN track "$CLIP" --init-box "$BOX" -q --no-progress --csv "$TMP/e.csv" -o "$TMP/out.mp4") "
done
FRAMES=$($FLOOR decode "$CLIP" | cut -d' ' -f1)
median() { tr ' ' '\n' | grep -v '^$' | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
printf '%s: %s frames, %s rounds (wall time per whole process, median)\n' "$CLIP" "$FRAMES" "$ROUNDS"
declare -A FPS
for k in decode track track_csv transcode track_clip; do
  m=$(echo "${T[$k]}" | median)
  FPS[$k]=$(calc "$FRAMES / $m")
  printf '  %-12s %8.1f fps\n' "$k" "${FPS[$k]}"
done
printf 'ratios: track / decode-only = %.2f   track+csv / decode-only = %.2f   track+csv+clip / decode+encode = %.2f\n' \
  "$(calc "${FPS[track]} / ${FPS[decode]}")" \
  "$(calc "${FPS[track_csv]} / ${FPS[decode]}")" \
  "$(calc "${FPS[track_clip]} / ${FPS[transcode]}")"
