#!/usr/bin/env bash
# Tracking throughput on every sequence of ../shared/data/uav and OTB Car1 (and on truck4_2 with
# a target that is lost for long, `truck4_2:lost`), as the issue's bar states it: track (decode + track, one process, no outputs) ÷ decode-only (bench/floor.rs, the
# same OpenCV decoder), each the median wall time of ROUNDS runs, run in turn so both see the
# same load (these machines are shared and noisy: compare within a run, not across runs).
# With a second binary, both run in turn and are reported side by side (old, new). Each
# binary's CPU time (user + sys over all threads, median) follows its ratios: on a shared machine
# it is the steadier figure for comparing two builds.
#   bash bench/uav_fps.sh [ROUNDS] [BIN [NEW_BIN]]
# Defaults: 3 rounds; the release build of this tree.
set -euo pipefail
cd "$(dirname "$0")/.."
ROUNDS=${1:-3}
DATA=../shared/data
if [ ! -d "$DATA/uav" ]; then
  echo "uav_fps: $DATA/uav is absent; nothing to measure" >&2
  exit 1
fi
cargo build --release --quiet --example floor
FLOOR=target/release/examples/floor
BINS=("${@:2}")
if [ ${#BINS[@]} -eq 0 ]; then
  cargo build --release --quiet --bin ellitrack
  BINS=(target/release/ellitrack)
fi
calc() { awk "BEGIN { printf \"%.3f\", $1 }"; }
secs() { local t0 t1; t0=$(date +%s.%N); "$@" >/dev/null 2>&1; t1=$(date +%s.%N); calc "$t1 - $t0"; }
# Wall and CPU (user + sys, all threads) seconds of one run, "WALL CPU" (bash's own timer).
wall_cpu() {
  local TIMEFORMAT='%R %U %S' t
  t=$( { time "$@" >/dev/null 2>&1; } 2>&1 )
  echo "$t" | tail -1 | awk '{ printf "%.3f %.3f\n", $1, $2 + $3 }'
}
median() { tr ' ' '\n' | grep -v '^$' | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
seqs=()
for d in "$DATA"/uav/*/; do seqs+=("$(basename "$d")"); done
[ -d "$DATA/otb-car1" ] && seqs+=(car1)
# And a target lost for long (the whole-frame search after a loss, every reacquire_every
# frames): truck4_2's white car (15 x 9 px at 667,346 in frame 1) drives out of view at the
# roundabout and is lost for 85 of the 229 frames (no ground truth of its own: timing only).
[ -d "$DATA/uav/truck4_2" ] && seqs+=(truck4_2:lost)
printf '%-10s %7s' sequence decode_s
for b in "${BINS[@]}"; do printf ' %12s' "$(basename "$b")"; done
for b in "${BINS[@]}"; do printf ' %9s' "cpu_s"; done
printf '   (track / decode-only wall time, then CPU s; medians of %s rounds)\n' "$ROUNDS"
for s in "${seqs[@]}"; do
  if [ "$s" = car1 ]; then clip=$DATA/otb-car1/car1.mp4; box=$(head -1 "$DATA/otb-car1/groundtruth_rect.txt")
  elif [ "$s" = truck4_2:lost ]; then clip=$DATA/uav/truck4_2/truck4_2.mp4; box=667,346,15,9
  else clip=$DATA/uav/$s/$s.mp4; box=$(head -1 "$DATA/uav/$s/groundtruth_rect.txt"); fi
  declare -A T=() C=()
  for _ in $(seq "$ROUNDS"); do
    T[decode]+="$(secs "$FLOOR" decode "$clip") "
    for i in "${!BINS[@]}"; do
      read -r wall cpu < <(wall_cpu "${BINS[$i]}" track "$clip" --init-box "$box" -q --no-progress)
      T[$i]+="$wall "
      C[$i]+="$cpu "
    done
  done
  d=$(echo "${T[decode]}" | median)
  printf '%-10s %7.2f' "$s" "$d"
  for i in "${!BINS[@]}"; do printf ' %12.3f' "$(calc "$d / $(echo "${T[$i]}" | median)")"; done
  # CPU seconds (less noisy than wall time on a shared machine, for comparing builds).
  for i in "${!BINS[@]}"; do printf ' %9.2f' "$(echo "${C[$i]}" | median)"; done
  printf '\n'
  unset T C
done
