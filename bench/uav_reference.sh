#!/usr/bin/env bash
# ellitrack one-pass (OTB protocol: --init-box from line 1, never re-seeded) on every sequence of
# ../shared/data/uav and OTB Car1, scored by `ellitrack eval` with NaN ground-truth rows left out:
# success AUC, honest (share of the frames that vouch for their set whose true centre is within
# 2 px of the ellipse), useful (share of all frames that vouch, hold the centre and whose ellipse
# is no larger than the true box), statuses. With --opencv, OpenCV's contrib trackers run on the
# same frames too (bench/otb_reference.sh per sequence; slow: CSRT runs at ~0.05 of decode speed).
# The CSVs carry --csv-extra's columns; a second table counts the premise outcomes.
#   bash bench/uav_reference.sh [--opencv] [OUTDIR] [-- track options...]
# Default OUTDIR: target/uav-reference. ELLITRACK_BIN runs that binary instead of building one
# (to measure a saved build while the tree changes).
set -euo pipefail
cd "$(dirname "$0")/.."
OPENCV=0
if [ "${1:-}" = "--opencv" ]; then OPENCV=1; shift; fi
OUT=${1:-target/uav-reference}
[ $# -gt 0 ] && shift
[ "${1:-}" = "--" ] && shift
DATA=../shared/data
if [ ! -d "$DATA/uav" ]; then
  echo "uav_reference: $DATA/uav is absent; nothing to measure" >&2
  exit 1
fi
BIN=${ELLITRACK_BIN:-}
if [ -z "$BIN" ]; then
  cargo build --release --quiet --bin ellitrack
  BIN=target/release/ellitrack
fi
mkdir -p "$OUT"
seqs=()
for d in "$DATA"/uav/*/; do seqs+=("$(basename "$d")"); done
[ -d "$DATA/otb-car1" ] && seqs+=(car1)
printf '%-10s %6s %6s %6s %7s  %s\n' sequence AUC honest useful vouch statuses
for s in "${seqs[@]}"; do
  if [ "$s" = car1 ]; then clip=$DATA/otb-car1/car1.mp4; gt=$DATA/otb-car1/groundtruth_rect.txt
  else clip=$DATA/uav/$s/$s.mp4; gt=$DATA/uav/$s/groundtruth_rect.txt; fi
  "$BIN" track "$clip" --init-box "$(head -1 "$gt")" --csv "$OUT/$s.csv" --csv-extra -q --no-progress "$@"
  "$BIN" eval --gt "$gt" --est "$OUT/$s.csv" --json > "$OUT/$s.json"
  python3 - "$OUT/$s.json" "$s" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))
h = m["honest"] if m["honest"] is not None else float("nan")
st = ", ".join(f"{k} {v}" for k, v in m["statuses"].items())
print("%-10s %6.3f %6.3f %6.3f %7d  %s" % (sys.argv[2], m["success_auc"], h, m["useful"], m["vouching"], st))
PY
  if [ "$OPENCV" = 1 ]; then bash bench/otb_reference.sh "$clip" "$gt" "$OUT/opencv-$s" | grep -vE '^ellitrack' || true; fi
done
# Why frames are not vouched for: per premise outcome (--csv-extra's premise column, counted by
# eval: a frame once for each check it failed), the frames and the share whose box was on the
# vehicle.
python3 - "$OUT" "${seqs[@]}" <<'PY'
import json, sys
out, seqs = sys.argv[1], sys.argv[2:]
order = ["verified", "no_match", "weak", "colour", "elsewhere", "adrift", "edge", "rival", "outside_set", "motion", "unconfirmed"]
print("\npremise outcomes: frames (share with the box on the vehicle)")
print("%-10s " % "sequence" + " ".join("%-12s" % k for k in order))
for s in seqs:
    p = json.load(open(f"{out}/{s}.json")).get("premise", {})
    cell = lambda k: f"{p[k]['frames']} ({p[k]['on_target']:.2f})" if k in p else "-"
    print("%-10s " % s + " ".join("%-12s" % cell(k) for k in order))
PY
