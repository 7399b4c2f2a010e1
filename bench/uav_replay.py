#!/usr/bin/env python3
"""Replay two rules on tracked runs without tracking again (docs/aerial-record.md, "What the
anchor says on its own").

Both change only what a run reports, not how it tracks, so they can be replayed from one set of
per-frame CSVs written with `--csv-extra` (bench/uav_variants.sh with `-- --csv-extra`, and the
eight reference runs the same way). Scored as `ellitrack eval` does: a frame vouches unless it is
`uncertain` or `lost`; it misses when the true centre lies more than 2 px outside the ellipse; it
is useful when it vouches, holds the centre and its ellipse is no larger than the true box.

    python3 bench/uav_replay.py restart N B RUNS_DIR [CLIPS_DIR]
        Each `reset`'s claim (its own frame and those after) withheld until N detections in a row
        are verified and the anchor itself agrees: its score at the detection at least B, and
        its peak at most `verify_margin` (0.1) above it or inside the update's strip. Prints
        the runs that change, then the misses removed, those left, and the vouching (and
        useful) frames withheld.
    python3 bench/uav_replay.py box-cap C RUNS_DIR [CLIPS_DIR]
        On `uncertain` and `lost` rows with a box, the box kept at its centre but held within
        [1/C, C] times the last claimed box's area scale. Prints the mean success AUC of every
        run and of the seven sequences, before and after, and the runs that change most.

A run's ground truth is CLIPS_DIR/NAME.txt (the variants'; default target/uav-variants/clips),
else ../shared/data/uav/NAME/groundtruth_rect.txt, or OTB Car1's for `car1`.
"""
import csv
import glob
import math
import os
import signal
import sys

# The ground truth's files, its reader and eval's per-frame judgement, as withhold_replay.py has them.
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from withhold_replay import SEVEN, holds, truth, truth_file  # noqa: E402

VERIFY_MARGIN = 0.1


def num(s):
    try:
        return float(s)
    except ValueError:
        return None


def true_box(gt, k):
    """Frame k's true box (x, y, w, h), or None past the file's end or on a row without one."""
    box = gt[k] if k < len(gt) else None
    return box if box and all(math.isfinite(v) for v in box) else None


def judged(row, box):
    """(misses, useful) of a row with an ellipse, against the true box."""
    within, tight = holds(row, box)
    return not within, within and tight


def runs(runs_dir, clips):
    for path in sorted(glob.glob(os.path.join(runs_dir, "*.csv"))):
        name = os.path.basename(path)[:-4]
        gt = truth_file(name, clips)
        if gt is None:
            continue
        rows = list(csv.DictReader(open(path)))
        if rows:
            yield name, rows, truth(gt)


def restart(n, bar, runs_dir, clips):
    tally = {"misses removed": 0, "misses left": 0, "vouching withheld": 0, "useful withheld": 0}
    for name, rows, gt in runs(runs_dir, clips):
        if "anchor_score" not in rows[0]:
            sys.exit(f"uav_replay: {name}.csv has no anchor columns (written without --csv-extra, or before them)")
        held, withheld, removed, left = None, 0, 0, 0
        for r in rows:
            k, status = int(r["frame"]) - 1, r["status"]
            if status == "reset":
                held = 0
            elif status in ("init", "lost"):
                held = None
            elif held is not None:
                best, at = num(r["anchor_score"]), num(r["anchor_score_at"])
                dx, dy = num(r["anchor_peak_dx"]), num(r["anchor_peak_dy"])
                sx, sy = num(r["strip_x"]), num(r["strip_y"])
                agrees = at is not None and at >= bar and r["premise"] == "verified"
                agrees = agrees and (
                    best - at <= VERIFY_MARGIN or (sx is not None and abs(dx) <= sx and abs(dy) <= sy)
                )
                held = held + 1 if agrees else 0
                if held >= n:
                    held = None
            vouches = status not in ("uncertain", "lost")
            box = true_box(gt, k)
            if box is None or not r["ell_cx"] or not vouches:
                continue
            outside, useful = judged(r, box)
            if held is not None:
                withheld += 1
                removed += outside
                tally["useful withheld"] += useful
            else:
                left += outside
        tally["misses removed"] += removed
        tally["misses left"] += left
        tally["vouching withheld"] += withheld
        if withheld:
            print(f"{name:16s} withheld {withheld:4d}  misses removed {removed:3d}  left {left:3d}")
    print(", ".join(f"{k} {v}" for k, v in tally.items()))


def iou(a, b):
    x0, y0 = max(a[0], b[0]), max(a[1], b[1])
    x1, y1 = min(a[0] + a[2], b[0] + b[2]), min(a[1] + a[3], b[1] + b[3])
    i = max(0.0, x1 - x0) * max(0.0, y1 - y0)
    return i / (a[2] * a[3] + b[2] * b[3] - i)


def auc(ious):
    return sum(sum(v > t * 0.05 for v in ious) for t in range(21)) / 21 / len(ious) if ious else 0.0


def box_cap(cap, runs_dir, clips):
    result = []
    for name, rows, gt in runs(runs_dir, clips):
        before, after, last = [], [], None
        for r in rows:
            box = true_box(gt, int(r["frame"]) - 1)
            if box is None:
                continue
            if not r["box_w"]:
                before.append(0.0)
                after.append(0.0)
                continue
            b = [float(r[c]) for c in ("box_x", "box_y", "box_w", "box_h")]
            before.append(iou(b, box))
            if r["status"] not in ("uncertain", "lost"):
                last = (b[2], b[3])
                after.append(before[-1])
                continue
            cx, cy, w, h = b[0] + b[2] / 2, b[1] + b[3] / 2, b[2], b[3]
            if last:
                f = math.sqrt(w * h / (last[0] * last[1]))
                g = min(max(f, 1 / cap), cap) / f
                w, h = w * g, h * g
            after.append(iou([cx - w / 2, cy - h / 2, w, h], box))
        result.append((name, auc(before), auc(after)))
    if not result:
        sys.exit(f"uav_replay: no runs with ground truth in {runs_dir}")
    mean = lambda xs: sum(xs) / len(xs) if xs else float("nan")
    seven = [r for r in result if r[0] in SEVEN]
    print(f"mean AUC of {len(result)} runs {mean([r[1] for r in result]):.4f} -> {mean([r[2] for r in result]):.4f}")
    print(f"mean AUC of the seven ({len(seven)} found) {mean([r[1] for r in seven]):.4f} -> {mean([r[2] for r in seven]):.4f}")
    for name, a, b in sorted(result, key=lambda r: -abs(r[2] - r[1]))[:10]:
        print(f"  {name:16s} {a:.3f} -> {b:.3f}")


def main(argv):
    signal.signal(signal.SIGPIPE, signal.SIG_DFL)
    try:
        if len(argv) >= 5 and argv[1] == "restart":
            restart(int(argv[2]), float(argv[3]), argv[4], argv[5] if len(argv) > 5 else "target/uav-variants/clips")
        elif len(argv) >= 4 and argv[1] == "box-cap":
            box_cap(float(argv[2]), argv[3], argv[4] if len(argv) > 4 else "target/uav-variants/clips")
        else:
            sys.exit(__doc__)
    except (OSError, ValueError, KeyError) as e:
        sys.exit(f"uav_replay: {e}")


if __name__ == "__main__":
    main(sys.argv)
