#!/usr/bin/env bash
# The noise floor of the stand-in tallies: the runs of bench/uav_variants.sh (with the same
# UAV_* options) and bench/uav_reference.sh once more on the same build, with the camera motion's
# error bound 0.02% larger (filter.ego_bound_px 0.5 -> 0.5001 px). Nobody would call that a change
# of behaviour, yet a track that meets a close decision (a restart on a look-alike, a drift held or
# not by how wide the set happened to be) can part ways with the first run there, as it does under
# any change of rounding. So two builds whose tallies differ by less than the two runs here do not
# differ in evidence. With BASE_DIR (the unperturbed runs of the same build), prints both and every
# run that changed (bench/uav_compare.py).
#   [UAV_MORE=1 ...] bash bench/uav_noise.sh [CLIPDIR] [OUTDIR] [BASE_DIR]
# Defaults: target/uav-variants/clips, target/uav-noise. ELLITRACK_BIN runs that binary.
set -euo pipefail
cd "$(dirname "$0")/.."
CLIPS=${1:-target/uav-variants/clips}
OUT=${2:-target/uav-noise}
BASE=${3:-}
BIN=${ELLITRACK_BIN:-}
if [ -z "$BIN" ]; then
  cargo build --release --quiet --bin ellitrack
  BIN=target/release/ellitrack
fi
mkdir -p "$OUT"
CFG=$OUT/perturbed.toml
"$BIN" config --print-default | sed 's/^ego_bound_px = 0\.5$/ego_bound_px = 0.5001/' > "$CFG"
grep -q '^ego_bound_px = 0.5001$' "$CFG" || { echo "uav_noise: the default ego_bound_px is not 0.5; edit $0" >&2; exit 1; }
ELLITRACK_BIN=$BIN bash bench/uav_variants.sh "$CLIPS" "$OUT" -- --config "$CFG"
ELLITRACK_BIN=$BIN bash bench/uav_reference.sh "$OUT/reference" -- --config "$CFG" > "$OUT/reference.txt"
cp "$OUT"/reference/*.json "$OUT"/
if [ -n "$BASE" ]; then
  python3 bench/uav_compare.py "$BASE" "$OUT"
fi
