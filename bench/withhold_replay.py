#!/usr/bin/env python3
"""Replay the claims of tracked runs under another `tracking.withhold_verified_frames`.

Withholding a claim changes only the `status` column: the boxes, sets and learning are the same
(docs/aerial-record.md, "A detection the colour check vetoes withholds the claim"). So the claims a rule would
make can be replayed from one set of per-frame CSVs written with `--csv-extra` (bench/uav_variants.sh
with `-- --csv-extra`, or bench/uav_reference.sh), without tracking again. For each K the replay
withholds an `update` row from a colour veto (a `colour` finding) until K verified updates in a
row, as the tracker does for colour vetoes (disputes, which the CSV does not mark apart, keep the
status they were written with), and scores it as `ellitrack eval` does: frames vouching for a
set whose true centre lies more than 2 px outside the ellipse, runs below honest 0.95, mean useful.
The runs must be written with `withhold_verified_frames = 1` (a replay can only withhold more);
K = 1 then reproduces them. Disputed withholding stays as written, so for K > 1 the figures are
a colour-veto-only replay, for comparison.

    python3 bench/withhold_replay.py RUNS_DIR CLIPS_DIR K[,K...]

RUNS_DIR holds NAME.csv per run; a run's ground truth is CLIPS_DIR/NAME.txt (the variants'), else
../shared/data/uav/NAME/groundtruth_rect.txt, or OTB Car1's for `car1`.
"""
import csv
import glob
import math
import os
import signal
import sys

SEVEN = ["car16_1", "car16_2", "truck4_1", "truck4_2", "S1301", "DriftCar1", "vot13_car"]
DATA = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "shared", "data")


def truth_file(name, clips):
    for path in (
        os.path.join(clips, name + ".txt"),
        os.path.join(DATA, "uav", name, "groundtruth_rect.txt"),
        os.path.join(DATA, "otb-car1", "groundtruth_rect.txt") if name == "car1" else "",
    ):
        if path and os.path.exists(path):
            return path
    return None


def truth(path):
    rows = []
    for line in open(path):
        try:
            v = [float(x) for x in line.strip().replace("\t", ",").replace(" ", ",").split(",")[:4]]
        except ValueError:
            v = [math.nan] * 4
        rows.append(v if len(v) == 4 else [math.nan] * 4)
    return rows


def holds(row, g):
    """Whether the true centre lies within 2 px of the row's ellipse, and the ellipse is no larger
    than the true box (eval's within-2-px and tight)."""
    cx, cy = g[0] + g[2] / 2, g[1] + g[3] / 2
    ex, ey = float(row["ell_cx"]), float(row["ell_cy"])
    a, b, c = float(row["ell_sxx"]), float(row["ell_sxy"]), float(row["ell_syy"])
    det = a * c - b * b
    dx, dy = cx - ex, cy - ey
    m = (c * dx * dx - 2 * b * dx * dy + a * dy * dy) / det if det > 0 else math.inf
    outside = 0.0 if m <= 1 else math.hypot(dx, dy) * (1 - 1 / math.sqrt(m))
    return outside <= 2.0, math.pi * math.sqrt(max(det, 0.0)) <= g[2] * g[3]


def replay(rows, gt, k):
    """(frames scored, vouching, vouching and held, useful) under the rule with K = k."""
    streak = math.inf

    def vouches(row):
        nonlocal streak
        findings = row["premise"].split("+") if row["premise"] else []
        status = row["status"]
        if status in ("init", "reset"):
            streak = math.inf
        elif "colour" in findings:
            streak = 0
        elif status == "update" and "verified" in findings:
            streak += 1
        elif streak < k and findings:
            streak = 0
        return status not in ("uncertain", "lost") and not (status == "update" and streak < k)

    return score(rows, gt, vouches)


def score(rows, gt, vouches):
    """(frames scored, vouching, vouching and held, useful): `vouches(row)` says, row by row in
    order (it may keep state from one row to the next), whether the row vouches for its set; the
    rows with ground truth are counted, as eval's honest and useful count them."""
    n = vouching = held = useful = 0
    for row in rows:
        claims = vouches(row)
        i = int(row["frame"]) - 1
        if i >= len(gt) or any(math.isnan(v) for v in gt[i]):
            continue
        n += 1
        if not claims or not row["ell_cx"]:
            vouching += claims
            continue
        within, tight = holds(row, gt[i])
        vouching += 1
        held += within
        useful += within and tight
    return n, vouching, held, useful


def load_runs(tool, runs, clips, column):
    """The runs of RUNS_DIR with their ground truth, as (name, rows, truth); a run without ground
    truth or without `column` (a `--csv-extra` column) is left out, and said so."""
    loaded = []
    for path in sorted(glob.glob(os.path.join(runs, "*.csv"))):
        name = os.path.basename(path)[:-4]
        gt_path = truth_file(name, clips)
        rows = list(csv.DictReader(open(path)))
        if gt_path is None or not rows or column not in rows[0]:
            print(f"{tool}: {path}: no ground truth or no --csv-extra columns; left out", file=sys.stderr)
            continue
        loaded.append((name, rows, truth(gt_path)))
    if not loaded:
        sys.exit(f"{tool}: {runs}: no run to replay")
    return loaded


def report(label, loaded, replay_run):
    """One line of figures over the runs, `replay_run(rows, gt)` giving each run's (frames
    scored, vouching, vouching and held, useful)."""
    misses, below, useful, seven = 0, [], [], []
    for name, rows, gt in loaded:
        n, vouching, held, u = replay_run(rows, gt)
        misses += vouching - held
        if vouching and held / vouching < 0.95:
            below.append(f"{name} {held / vouching:.3f}")
        useful.append(u / n if n else 0.0)
        if name in SEVEN:
            seven.append(useful[-1])
    mean7 = f"{sum(seven) / len(seven):.3f}" if seven else "-"
    print(
        f"{label}: runs {len(loaded)}  vouching for a miss {misses}  below honest 0.95 {len(below)}"
        f"  mean useful {sum(useful) / len(useful):.3f} (the seven {mean7})  {', '.join(below)}"
    )


def main():
    if len(sys.argv) != 4:
        sys.exit("usage: python3 bench/withhold_replay.py RUNS_DIR CLIPS_DIR K[,K...]")
    runs, clips, ks = sys.argv[1], sys.argv[2], [int(k) for k in sys.argv[3].split(",")]
    loaded = load_runs("withhold_replay", runs, clips, "premise")
    for k in ks:
        report(f"K={k}", loaded, lambda rows, gt: replay(rows, gt, k))


if __name__ == "__main__":
    signal.signal(signal.SIGPIPE, signal.SIG_DFL)
    main()
