#!/usr/bin/env bash
# Many clips: 16 synthetic clips through sequential `track` calls and through `batch --jobs J`
# (default auto, and 2), alternated in each round so the shared machine's load hits both; then a
# second `batch` on the finished folder (nothing to do), and a kill -9 in the middle of a batch
# followed by a re-run, compared with the uninterrupted outputs.
#   bash bench/batch.sh [CLIPS] [FRAMES] [ROUNDS]     # defaults 16 250 3
set -euo pipefail
cd "$(dirname "$0")/.."
calc() { awk "BEGIN { printf \"%.6f\", $1 }"; }
cargo build --release --quiet --bin ellitrack
BIN=$PWD/target/release/ellitrack
N=${1:-16}
FRAMES=${2:-250}
ROUNDS=${3:-3}
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
echo "input,init_box,gt,name" >"$TMP/m.csv"
for i in $(seq "$N"); do
  $BIN synth "$TMP/s$i" --seed "$i" --frames "$FRAMES" 2>/dev/null
  echo "s$i/clip.avi,gt,s$i/groundtruth_rect.txt,c$i" >>"$TMP/m.csv"
done
secs() { local t0 t1; t0=$(date +%s.%N); "$@" >/dev/null 2>&1; t1=$(date +%s.%N); calc "$t1 - $t0"; }
sequential() {
  for i in $(seq "$N"); do
    mkdir -p "$TMP/seq/c$i"
    $BIN track "$TMP/s$i/clip.avi" --init-box "$(head -1 "$TMP/s$i/groundtruth_rect.txt")" \
      --gt "$TMP/s$i/groundtruth_rect.txt" -q --no-progress --csv "$TMP/seq/c$i/estimates.csv" \
      --summary-json "$TMP/seq/c$i/summary.json" --mot "$TMP/seq/c$i/mot.txt"
  done
}
declare -A T
for r in $(seq "$ROUNDS"); do
  rm -rf "$TMP/seq" "$TMP/auto" "$TMP/two"
  T[sequential]+="$(secs sequential) "
  T[auto]+="$(secs $BIN batch "$TMP/m.csv" --out "$TMP/auto" --jobs auto) "
  T[two]+="$(secs $BIN batch "$TMP/m.csv" --out "$TMP/two" --jobs 2) "
  T[again]+="$(secs $BIN batch "$TMP/m.csv" --out "$TMP/auto" --jobs auto) "
done
median() { tr ' ' '\n' | grep -v '^$' | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
printf '%s clips x %s frames (480x270), %s rounds, %s cores, median wall time:\n' "$N" "$FRAMES" "$ROUNDS" "$(nproc)"
for k in sequential auto two again; do printf '  %-11s %7.2f s\n' "$k" "$(echo "${T[$k]}" | median)"; done
printf '  (auto = --jobs auto = %s here; two = --jobs 2; again = a second batch on the finished folder)\n' \
  "$($BIN batch "$TMP/m.csv" --out "$TMP/auto" -v 2>&1 | sed -n 's/.*, \([0-9]*\) at a time.*/\1/p')"
$BIN batch "$TMP/m.csv" --out "$TMP/auto" 2>&1 | tail -1

# kill -9 in the middle, then the same command again
rm -rf "$TMP/killed"
$BIN batch "$TMP/m.csv" --out "$TMP/killed" --jobs 1 --no-progress &
pid=$!
while [ "$(find "$TMP/killed" -name .done 2>/dev/null | wc -l)" -lt $((N / 2)) ]; do sleep 0.05; done
kill -9 "$pid"
wait "$pid" 2>/dev/null || true
before=$(find "$TMP/killed" -name .done | wc -l)
echo "killed with $before of $N clips done; re-run:"
$BIN batch "$TMP/m.csv" --out "$TMP/killed" --jobs 1 2>&1 | tail -1
same=0
for i in $(seq "$N"); do
  cmp -s "$TMP/killed/c$i/estimates.csv" "$TMP/auto/c$i/estimates.csv" \
    && cmp -s "$TMP/killed/c$i/mot.txt" "$TMP/auto/c$i/mot.txt" && same=$((same + 1))
done
$BIN batch-report "$TMP/killed" 2>/dev/null
$BIN batch-report "$TMP/auto" 2>/dev/null
cmp -s "$TMP/killed/report.csv" "$TMP/auto/report.csv" && cmp -s "$TMP/killed/report.json" "$TMP/auto/report.json" \
  && rep=identical || rep=DIFFERENT
echo "after the re-run: $same of $N clips with CSV and MOT identical to the uninterrupted run; reports $rep"
