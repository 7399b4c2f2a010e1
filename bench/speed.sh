#!/usr/bin/env bash
# End-to-end speed on a 640×480 clip, side by side in one run (medians of ROUNDS):
#   (a) ellitrack track with overlay, CSV and clip output,
#   (b) the decode+encode floor (read and write the clip, no processing),
#   (c) a Python/OpenCV reference pipeline (MOG2 + cv2.KalmanFilter + drawing + VideoWriter),
# all writing MJPG .avi, and prints the ratios. Installs opencv-python-headless in a venv under
# target/ the first time (PyPI). Usage: bash bench/speed.sh [ROUNDS]
set -euo pipefail
cd "$(dirname "$0")/.."
calc() { awk "BEGIN { printf \"%.6f\", $1 }"; }
ROUNDS=${1:-3}
cargo build --release --quiet --bin ellitrack --example floor
BIN=target/release/ellitrack
FLOOR=target/release/examples/floor
VENV=target/bench-venv
if [ ! -x "$VENV/bin/python" ]; then
  python3 -m venv "$VENV"
  "$VENV/bin/pip" install --quiet opencv-python-headless numpy
fi
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
$BIN synth "$TMP/clip" --width 640 --height 480 --vehicle-size 80x36 --speed 120 --frames 450 --seed 5 >/dev/null 2>&1
CLIP="$TMP/clip/clip.avi"
BOX=$(head -1 "$TMP/clip/groundtruth_rect.txt")
secs() { local t0 t1; t0=$(date +%s.%N); "$@" >/dev/null 2>&1; t1=$(date +%s.%N); calc "$t1 - $t0"; }
A=""; B=""; C=""
for _ in $(seq "$ROUNDS"); do
  A+="$(secs $BIN track "$CLIP" --init-box "$BOX" -q --no-progress --csv "$TMP/e.csv" -o "$TMP/a.avi") "
  B+="$(secs $FLOOR transcode "$CLIP" "$TMP/b.avi") "
  C+="$(secs "$VENV/bin/python" bench/reference_pipeline.py "$CLIP" "$TMP/c.avi") "
done
median() { tr ' ' '\n' | grep -v '^$' | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
N=$($FLOOR decode "$CLIP" | cut -d' ' -f1)
fa=$(calc "$N / $(echo "$A" | median)")
fb=$(calc "$N / $(echo "$B" | median)")
fc=$(calc "$N / $(echo "$C" | median)")
printf '640x480, %s frames, %s rounds (whole-process wall time, median)\n' "$N" "$ROUNDS"
printf '  (a) ellitrack track + overlay + CSV + clip   %7.1f fps\n' "$fa"
printf '  (b) decode+encode floor                      %7.1f fps\n' "$fb"
printf '  (c) Python/OpenCV reference pipeline         %7.1f fps\n' "$fc"
printf 'ratios: a/b = %.2f (goal >= 0.8)   a/c = %.2f (goal >= 2)\n' "$(calc "$fa / $fb")" "$(calc "$fa / $fc")"
