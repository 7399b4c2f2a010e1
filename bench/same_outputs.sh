#!/usr/bin/env bash
# Do two ellitrack binaries give the same outputs? Runs both on the demo clip, Car1 (when
# ../shared/data has it) and synthetic clips (default, motion, colour and NCC detectors, the
# Kalman comparison), the `filter` command with each estimator and `simulate`, and compares the
# CSV, MOT and summary JSON byte for byte (the summary without its timing fields).
#
#   bash bench/same_outputs.sh OLD_BINARY NEW_BINARY
#
# The NCC configuration is the old binary's default with appearance_model = "ncc" (a newer
# binary reads an older configuration). For a refactor that must not change behaviour: build the old commit into another worktree
# (git worktree add /tmp/old OLD && cargo build --release there), then run this.
set -euo pipefail
[ $# -eq 2 ] || { echo "usage: $0 OLD_BINARY NEW_BINARY" >&2; exit 2; }
HERE=$(cd "$(dirname "$0")/.." && pwd)
WORK=$(mktemp -d); trap 'rm -rf "$WORK"' EXIT
CAR1="$HERE/../shared/data/otb-car1"
"$2" synth "$WORK/synth" --frames 120 --scale-rate 0.1 >/dev/null 2>&1
printf 'a = [[1.0, 0.1], [0.0, 1.0]]\nc = [[1.0, 0.0]]\nprocess_shape = [[0.0004, 0.0], [0.0, 0.04]]\nsigma = [0.3]\ninit_centre = [0.0, 0.0]\ninit_shape = [[9.0, 0.0], [0.0, 9.0]]\n' >"$WORK/model.toml"
awk 'BEGIN { srand(1); x = 0; v = 0.3; print "k,y0"; for (k = 0; k < 200; k++) { x += 0.1 * v; v += rand() * 0.4 - 0.2; if (k % 7) printf "%d,%.4f\n", k, x + rand() * 0.6 - 0.3; else printf "%d,\n", k } }' >"$WORK/meas.csv"
"$1" config --print-default | sed 's/^appearance_model = .*/appearance_model = "ncc"/' >"$WORK/ncc.toml"
S="$WORK/synth"; INIT=$(head -1 "$S/groundtruth_rect.txt")

outputs() { # BIN OUT
    local B=$1 O=$2; mkdir -p "$O"
    "$B" demo --out "$O/demo" --no-progress >/dev/null 2>&1
    if [ -f "$CAR1/car1.mp4" ]; then
        "$B" track "$CAR1/car1.mp4" --init-box "$(head -1 "$CAR1/groundtruth_rect.txt")" --gt "$CAR1/groundtruth_rect.txt" \
            --csv "$O/car1.csv" --csv-extra --mot "$O/car1.mot" --summary-json "$O/car1.json" --compare -q 2>/dev/null
    fi
    "$B" track "$S/clip.avi" --gt "$S/groundtruth_rect.txt" --csv "$O/synth.csv" --mot "$O/synth.mot" --summary-json "$O/synth.json" -q 2>/dev/null
    "$B" track "$S/clip.avi" --init-box "$INIT" --detector motion --csv "$O/synth-motion.csv" -q 2>/dev/null
    "$B" track "$S/clip.avi" --detector color --csv "$O/synth-color.csv" -q 2>/dev/null
    "$B" track "$S/clip.avi" --config "$WORK/ncc.toml" --init-box "$INIT" --csv "$O/synth-ncc.csv" -q 2>/dev/null
    for f in setmember kalman paper; do "$B" filter "$WORK/meas.csv" --model "$WORK/model.toml" --filter $f >"$O/filter-$f.csv"; done
    "$B" simulate --out "$O/sim" >/dev/null 2>&1
    cp "$O/demo/estimates.csv" "$O/demo.csv"; cp "$O/demo/summary.json" "$O/demo.json"; cp "$O/sim/simulate.csv" "$O/simulate.csv"
    # timing fields differ run to run; the input path differs between the two output folders
    for j in "$O"/*.json; do sed -i -E '/"(elapsed_s|fps_processing|input)":/d' "$j"; done
}
outputs "$1" "$WORK/a"; outputs "$2" "$WORK/b"
n=0; bad=0
for f in "$WORK"/a/*.csv "$WORK"/a/*.mot "$WORK"/a/*.json; do
    n=$((n + 1)); g="$WORK/b/$(basename "$f")"
    if cmp -s "$f" "$g"; then echo "same      $(basename "$f")"; else echo "DIFFERENT $(basename "$f")"; bad=$((bad + 1)); fi
done
echo "$((n - bad)) of $n outputs identical"
[ $bad -eq 0 ]
