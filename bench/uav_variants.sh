#!/usr/bin/env bash
# A wider check than the eight reference runs, against tuning to one clip: every sequence of
# ../shared/data/uav and OTB Car1 started again at 1/3 and at 1/2 of its length (the first valid
# ground-truth row from there; a new first box, new dynamics, often a new target size) and run at
# half its frame rate (every second frame: twice the motion per frame). 24 one-pass runs, scored
# like bench/uav_reference.sh; the table (misses: frames vouching for a set that misses the truth),
# the means and the sequences below honest 0.95. bench/uav_compare.py compares two OUTDIRs.
# With UAV_MORE=1, 24 more: each restarted at 1/6 and 5/6 of its length, and at a third of its
# frame rate (48 variant runs; with bench/uav_reference.sh's 8, 56; ~8 more minutes of encoding once).
# With UAV_FRESH=1, 40 more that no setting was chosen on (held-out stand-ins): each restarted at
# 1/4 and 2/3 of its length, its odd frames at half rate (-h1), at half resolution (-s: every
# box halved, so truck4_1's truck is 5 x 4 px), and with every frame shown twice at twice the
# rate (-d: duplicated frames, re-encoded; ~10 more minutes of encoding once).
# With UAV_WARP=1, 16 more: each seen by a camera that rolls (-r: 0.25 degrees a frame about the
# frame's centre, as UAVDT's turning views) and one that zooms (-z: in to 1.5x and out again every
# 300 frames, as a helicopter's), made by bench/warp.rs with the ground truth mapped by the same
# warp (~8 more minutes of encoding once).
# With UAV_DEGRADE=1, 32 more through a poorer camera or link, the ground truth as it is: heavy
# compression (-q: H.264 at CRF 38, blocks and smeared texture, as a weak downlink), sensor noise
# (-n: ±24 grey levels, new every frame), defocus (-g: a Gaussian blur of 2 px) and an exposure
# that pumps (-e: brightness ±0.12 and contrast ±20% on periods of 3 and 4.3 s, as an automatic
# exposure hunting); ~10 more minutes of encoding once, 1.4 GB (the noisy clips are most of it).
# With UAV_OCCLUDE=1, 8 more: a solid grey occluder over the target's path for one second from
# the middle of the clip (-c: a sign, a bridge, a tree), the truth behind it kept (~3 more
# minutes of encoding once).
# With UAV_REVERSE=1, 8 more: each played backwards (-b: from its last valid ground-truth row to
# its first), the truth reversed with it: a flyover becomes a fly-away, a car that grew shrinks,
# a new first box and first appearance (~5 more minutes of encoding once).
# With UAV_PAN=1, 8 more: a camera that pans off the target and back (-v: a window half the
# frame's size that follows the target, swings it out of view from the middle of the clip for
# 1.5 s and back, made by bench/pan.rs; rows out of view are nan, as UAV123's), so the target
# leaves the view and must be found again (~3 more minutes of encoding once).
#   [UAV_MORE=1] [UAV_FRESH=1] [UAV_WARP=1] [UAV_DEGRADE=1] [UAV_OCCLUDE=1] [UAV_REVERSE=1] [UAV_PAN=1] bash bench/uav_variants.sh [CLIPDIR] [OUTDIR] [-- track options...]
# CLIPDIR (default target/uav-variants/clips) keeps the re-encoded clips (H.264, CRF 12; made
# once, ~8 min on 2 cores). ELLITRACK_BIN runs that binary instead of building one.
set -euo pipefail
cd "$(dirname "$0")/.."
CLIPS=${1:-target/uav-variants/clips}
OUT=${2:-target/uav-variants/runs}
[ $# -gt 0 ] && shift
[ $# -gt 0 ] && shift
[ "${1:-}" = "--" ] && shift
DATA=../shared/data
if [ ! -d "$DATA/uav" ]; then
  echo "uav_variants: $DATA/uav is absent; nothing to measure" >&2
  exit 1
fi
BIN=${ELLITRACK_BIN:-}
if [ -z "$BIN" ]; then
  cargo build --release --quiet --bin ellitrack
  BIN=target/release/ellitrack
fi
mkdir -p "$CLIPS" "$OUT"
WARP=
if [ "${UAV_WARP:-0}" = 1 ]; then
  cargo build --release --quiet --example warp
  WARP=target/release/examples/warp
fi
PAN=
if [ "${UAV_PAN:-0}" = 1 ]; then
  cargo build --release --quiet --example pan
  PAN=target/release/examples/pan
fi
encode() { # in out filter [crf]: re-encode the frames the select filter keeps, written atomically
  [ -s "$2" ] && return 0
  ffmpeg -loglevel error -y -i "$1" -vf "$3" -vsync 0 -c:v libx264 -crf "${4:-12}" -pix_fmt yuv420p "$2.part.mp4"
  mv "$2.part.mp4" "$2"
}
warped() { # name clip gt tag roll_deg_per_frame zoom_amp zoom_period (appends the name)
  local out=$CLIPS/$1-$4.mp4 size rate
  names+=("$1-$4")
  [ -s "$out" ] && [ -s "$CLIPS/$1-$4.txt" ] && return 0
  size=$(ffprobe -v error -select_streams v:0 -show_entries stream=width,height -of csv=p=0:s=x "$2")
  rate=$(ffprobe -v error -select_streams v:0 -show_entries stream=r_frame_rate -of csv=p=0 "$2")
  "$WARP" "$2" "$3" "$CLIPS/$1-$4.txt" "$5" "$6" "$7" |
    ffmpeg -loglevel error -y -f rawvideo -pix_fmt bgr24 -s "$size" -r "$rate" -i - \
      -c:v libx264 -crf 12 -pix_fmt yuv420p "$out.part.mp4"
  mv "$out.part.mp4" "$out"
}
panned() { # name clip gt (appends the name): the window of bench/pan.rs, its size from its stderr
  local out=$CLIPS/$1-v.mp4 rate fps size
  names+=("$1-v")
  [ -s "$out" ] && [ -s "$CLIPS/$1-v.txt" ] && return 0
  rate=$(ffprobe -v error -select_streams v:0 -show_entries stream=r_frame_rate -of csv=p=0 "$2")
  fps=$(awk -F/ '{ printf "%.6f", $1 / ($2 ? $2 : 1) }' <<< "$rate")
  "$PAN" "$2" "$3" "$CLIPS/$1-v.txt" "$fps" > "$CLIPS/$1-v.bgr" 2> "$CLIPS/$1-v.size"
  size=$(tail -1 "$CLIPS/$1-v.size")
  ffmpeg -loglevel error -y -f rawvideo -pix_fmt bgr24 -s "$size" -r "$rate" -i "$CLIPS/$1-v.bgr" \
    -c:v libx264 -crf 12 -pix_fmt yuv420p "$out.part.mp4"
  rm -f "$CLIPS/$1-v.bgr" "$CLIPS/$1-v.size"
  mv "$out.part.mp4" "$out"
}
names=()
make_variants() { # name clip gt (appends the variants' names to names)
  local name=$1 clip=$2 gt=$3 n k
  n=$(wc -l < "$gt")
  local starts="3 2"
  [ "${UAV_MORE:-0}" = 1 ] && starts="3 2 6 1.2"
  [ "${UAV_FRESH:-0}" = 1 ] && starts="$starts 4 1.5"
  for part in $starts; do
    k=$(awk -v n="$n" -v p="$part" 'BEGIN { print int(n / p) }')
    while awk -v k=$((k + 1)) 'NR == k' "$gt" | grep -qi nan; do k=$((k + 1)); done
    encode "$clip" "$CLIPS/$name-o$k.mp4" "select=gte(n\,$k)"
    tail -n +$((k + 1)) "$gt" > "$CLIPS/$name-o$k.txt"
    names+=("$name-o$k")
  done
  encode "$clip" "$CLIPS/$name-h.mp4" "select=not(mod(n\,2))"
  awk 'NR % 2 == 1' "$gt" > "$CLIPS/$name-h.txt"
  names+=("$name-h")
  if [ "${UAV_MORE:-0}" = 1 ]; then
    encode "$clip" "$CLIPS/$name-t.mp4" "select=not(mod(n\,3))"
    awk 'NR % 3 == 1' "$gt" > "$CLIPS/$name-t.txt"
    names+=("$name-t")
  fi
  if [ "${UAV_FRESH:-0}" = 1 ]; then
    encode "$clip" "$CLIPS/$name-h1.mp4" "select=mod(n\,2)"
    awk 'NR % 2 == 0' "$gt" > "$CLIPS/$name-h1.txt"
    names+=("$name-h1")
    encode "$clip" "$CLIPS/$name-s.mp4" "scale=iw/2:ih/2:flags=area"
    awk -F'[,\t ]+' '{ if ($1 ~ /nan/) print "nan,nan,nan,nan";
      else printf "%.2f,%.2f,%.2f,%.2f\n", $1 / 2, $2 / 2, $3 / 2, $4 / 2 }' "$gt" > "$CLIPS/$name-s.txt"
    names+=("$name-s")
    local rate
    rate=$(ffprobe -v error -select_streams v:0 -show_entries stream=r_frame_rate -of csv=p=0 "$clip")
    encode "$clip" "$CLIPS/$name-d.mp4" "fps=fps=2*($rate)"
    awk '{ print; print }' "$gt" > "$CLIPS/$name-d.txt"
    names+=("$name-d")
  fi
  if [ "${UAV_DEGRADE:-0}" = 1 ]; then
    local tag filter crf
    for spec in "q|null|38" "n|noise=alls=24:allf=t+u|12" "g|gblur=sigma=2|12" \
      "e|eq=eval=frame:brightness=0.12*sin(2*PI*t/3):contrast=1+0.2*sin(2*PI*t/4.3)|12"; do
      IFS='|' read -r tag filter crf <<< "$spec"
      encode "$clip" "$CLIPS/$name-$tag.mp4" "$filter" "$crf"
      cp "$gt" "$CLIPS/$name-$tag.txt"
      names+=("$name-$tag")
    done
  fi
  if [ "${UAV_OCCLUDE:-0}" = 1 ]; then
    # A solid grey occluder for one second from the middle of the clip, over all the target
    # passes in that second (the union of its boxes, 15% larger); the truth behind it is kept.
    local rate box
    rate=$(ffprobe -v error -select_streams v:0 -show_entries stream=r_frame_rate -of csv=p=0 "$clip")
    box=$(awk -F'[,\t ]+' -v n="$(wc -l < "$gt")" -v len="$(awk "BEGIN { printf \"%d\", $rate + 0.5 }")" '
      BEGIN { a = int(n / 2) }
      NR > a && $1 !~ /nan/ && !started { started = 1; a = NR - 1 }
      started && NR <= a + len && $1 !~ /nan/ {
        if (!seen || $1 < x0) x0 = $1; if (!seen || $2 < y0) y0 = $2
        if (!seen || $1 + $3 > x1) x1 = $1 + $3; if (!seen || $2 + $4 > y1) y1 = $2 + $4; seen = 1 }
      END { mx = 0.075 * (x1 - x0); my = 0.075 * (y1 - y0); x = int(x0 - mx); y = int(y0 - my)
        if (x < 0) x = 0; if (y < 0) y = 0
        printf "%d %d %d %d %d %d", x, y, int(x1 - x0 + 2 * mx) + 1, int(y1 - y0 + 2 * my) + 1, a, a + len - 1 }' "$gt")
    read -r bx by bw bh fa fb <<< "$box"
    encode "$clip" "$CLIPS/$name-c.mp4" \
      "drawbox=x=$bx:y=$by:w=$bw:h=$bh:color=0x808080:t=fill:enable='between(n\,$fa\,$fb)'"
    cp "$gt" "$CLIPS/$name-c.txt"
    names+=("$name-c")
  fi
  if [ "${UAV_REVERSE:-0}" = 1 ]; then
    # Backwards from the last valid ground-truth row (rows of nan at the end are left out).
    local tail_nan
    tail_nan=$(tac "$gt" | awk '!/nan/ { print NR - 1; exit }')
    encode "$clip" "$CLIPS/$name-b.mp4" "reverse,select=gte(n\,$tail_nan)"
    tac "$gt" | tail -n +$((tail_nan + 1)) > "$CLIPS/$name-b.txt"
    names+=("$name-b")
  fi
  if [ "${UAV_WARP:-0}" = 1 ]; then
    warped "$name" "$clip" "$gt" r 0.25 0 0
    warped "$name" "$clip" "$gt" z 0 0.5 300
  fi
  if [ "${UAV_PAN:-0}" = 1 ]; then
    panned "$name" "$clip" "$gt"
  fi
}
for d in "$DATA"/uav/*/; do
  s=$(basename "$d")
  make_variants "$s" "$d/$s.mp4" "$d/groundtruth_rect.txt"
done
[ -d "$DATA/otb-car1" ] && make_variants car1 "$DATA/otb-car1/car1.mp4" "$DATA/otb-car1/groundtruth_rect.txt"
for s in "${names[@]}"; do
  v=$CLIPS/$s.mp4
  "$BIN" track "$v" --init-box "$(head -1 "$CLIPS/$s.txt")" --csv "$OUT/$s.csv" -q --no-progress "$@" 2>/dev/null
  "$BIN" eval --gt "$CLIPS/$s.txt" --est "$OUT/$s.csv" --json > "$OUT/$s.json"
done
python3 - "$OUT" "${names[@]}" <<'PY'
import json, math, sys
rows = []
for s in sorted(sys.argv[2:]):
    m = json.load(open(f"{sys.argv[1]}/{s}.json"))
    h = m["honest"] if m["honest"] is not None else float("nan")
    miss = 0 if math.isnan(h) else round(m["vouching"] * (1 - h))
    rows.append((s, m["success_auc"], h, m["useful"], m["vouching"], miss))
print("%-16s %6s %6s %6s %6s %6s" % ("variant", "AUC", "honest", "useful", "vouch", "misses"))
for r in rows:
    print("%-16s %6.3f %6.3f %6.3f %6d %6d" % r)
hs = [r[2] for r in rows if not math.isnan(r[2])]
n = len(rows)
print("mean AUC %.3f, mean useful %.3f; %d frames vouching for a set that misses the truth; honest below 0.95 on %d of %d (lowest %.3f)"
      % (sum(r[1] for r in rows) / n, sum(r[3] for r in rows) / n, sum(r[5] for r in rows), sum(h < 0.95 for h in hs), len(hs), min(hs)))
PY
