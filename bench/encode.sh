#!/usr/bin/env bash
# Clip encoders side by side on one 640×480 clip in one run (these machines are shared and noisy:
# compare within a run, not across runs). Every command runs once per round, in turn; the median
# wall time of each is reported as a ratio to the decode + MJPG .avi floor, with its file size.
#   bash bench/encode.sh [ROUNDS] [FRAMES]          (defaults: 5 rounds, 450 frames)
# Needs the ffmpeg program (apt-get install ffmpeg) for the ffmpeg rows.
set -euo pipefail
cd "$(dirname "$0")/.."
calc() { awk "BEGIN { printf \"%.6f\", $1 }"; }
ROUNDS=${1:-5}
FRAMES=${2:-450}
cargo build --release --quiet --bin ellitrack --example encoders
BIN=target/release/ellitrack
ENC=target/release/examples/encoders
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
$BIN synth "$TMP/clip" --width 640 --height 480 --vehicle-size 80x36 --speed 120 --frames "$FRAMES" --seed 5 >/dev/null 2>&1
CLIP="$TMP/clip/clip.avi"
BOX=$(head -1 "$TMP/clip/groundtruth_rect.txt")
cfg() { printf '[output]\nencoder = "%s"\nh264_preset = "%s"\n' "$1" "$2" > "$TMP/$3.toml"; }
cfg opencv superfast opencv; cfg ffmpeg ultrafast uf; cfg ffmpeg superfast sf; cfg ffmpeg veryfast vf
TRACK=(track "$CLIP" --init-box "$BOX" -q --no-progress --csv "$TMP/e.csv")
# name | output file (for its size) | command
ROWS=(
  "decode only||$ENC decode $CLIP"
  "decode + MJPG .avi (OpenCV)|$TMP/mjpg.avi|$ENC cv $CLIP $TMP/mjpg.avi MJPG"
  "decode + mp4v .mp4 (OpenCV)|$TMP/mp4v.mp4|$ENC cv $CLIP $TMP/mp4v.mp4 mp4v"
  "decode + H.264 OpenCV writer (x264 medium)|$TMP/cv.mp4|$ENC cv $CLIP $TMP/cv.mp4 avc1"
  "decode + ffmpeg pipe bgr24, superfast|$TMP/bgr.mp4|$ENC pipe $CLIP $TMP/bgr.mp4 superfast bgr"
  "decode + ffmpeg pipe I420, ultrafast|$TMP/uf.mp4|$ENC pipe $CLIP $TMP/uf.mp4 ultrafast i420"
  "decode + ffmpeg pipe I420, superfast|$TMP/sf.mp4|$ENC pipe $CLIP $TMP/sf.mp4 superfast i420"
  "decode + ffmpeg pipe I420, superfast zerolatency|$TMP/zl.mp4|$ENC pipe $CLIP $TMP/zl.mp4 superfast i420 zerolatency"
  "decode + ffmpeg pipe I420, veryfast|$TMP/vf.mp4|$ENC pipe $CLIP $TMP/vf.mp4 veryfast i420"
  "track, no clip||$BIN ${TRACK[*]}"
  "track -o .avi (MJPG)|$TMP/t.avi|$BIN ${TRACK[*]} -o $TMP/t.avi"
  "track -o .mp4, encoder=opencv|$TMP/tcv.mp4|$BIN ${TRACK[*]} --config $TMP/opencv.toml -o $TMP/tcv.mp4"
  "track -o .mp4, ffmpeg ultrafast (default)|$TMP/tuf.mp4|$BIN ${TRACK[*]} --config $TMP/uf.toml -o $TMP/tuf.mp4"
  "track -o .mp4, ffmpeg superfast|$TMP/tsf.mp4|$BIN ${TRACK[*]} --config $TMP/sf.toml -o $TMP/tsf.mp4"
  "track -o .mp4, ffmpeg veryfast|$TMP/tvf.mp4|$BIN ${TRACK[*]} --config $TMP/vf.toml -o $TMP/tvf.mp4"
)
secs() { local t0 t1; t0=$(date +%s.%N); $1 >/dev/null 2>"$TMP/err" || { echo "failed: $1: $(tail -1 "$TMP/err")" >&2; exit 1; }; t1=$(date +%s.%N); calc "$t1 - $t0"; }
declare -a T
for _ in $(seq "$ROUNDS"); do
  for i in "${!ROWS[@]}"; do
    T[i]+="$(secs "${ROWS[i]##*|}") "
  done
done
median() { tr ' ' '\n' | grep -v '^$' | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
declare -a M
for i in "${!ROWS[@]}"; do M[i]=$(echo "${T[i]}" | median); done
printf '640x480, %s frames, %s rounds (median whole-process wall time); speed as a ratio to decode + MJPG:\n' "$FRAMES" "$ROUNDS"
printf '| %-50s | %8s | %10s | %8s |\n' "command" "fps" "× MJPG" "MB"
for i in "${!ROWS[@]}"; do
  IFS='|' read -r name file _ <<<"${ROWS[i]}"
  size=$([ -n "$file" ] && calc "$(stat -c %s "$file") / 1e6" || echo "-")
  printf '| %-50s | %8.1f | %10.2f | %8s |\n' "$name" "$(calc "$FRAMES / ${M[i]}")" "$(calc "${M[1]} / ${M[i]}")" \
    "$([ "$size" = "-" ] && echo - || printf '%.2f' "$size")"
done
i_def=12; i_cv=11
printf 'track -o .mp4 (default) / decode + MJPG .avi = %.2f (goal >= 0.6); / track with OpenCV'"'"'s H.264 writer = %.2f\n' \
  "$(calc "${M[1]} / ${M[i_def]}")" "$(calc "${M[i_cv]} / ${M[i_def]}")"
# The default output must be what a browser plays: H.264, yuv420p, the index (moov) before the data.
if command -v ffprobe >/dev/null; then
  printf 'default .mp4: %s; ' "$(ffprobe -v error -select_streams v:0 -show_entries stream=codec_name,profile,pix_fmt -of csv=p=0 "$TMP/tuf.mp4")"
fi
python3 - "$TMP/tuf.mp4" <<'PY'
import struct, sys
d = open(sys.argv[1], 'rb').read(); i = 0; order = []
while i + 8 <= len(d):
    size, kind = struct.unpack('>I4s', d[i:i + 8]); order.append(kind.decode())
    size = struct.unpack('>Q', d[i + 8:i + 16])[0] if size == 1 else size
    i += size if size else len(d)
print('top-level boxes', ' '.join(order), '(faststart)' if order.index('moov') < order.index('mdat') else '(NOT faststart)')
PY
