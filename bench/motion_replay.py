#!/usr/bin/env python3
"""Replay the claims of tracked runs with the motion check's "beside" reaching B boxes.

The motion check (`src/vision/moving.rs`) disputes a detection when the strongest motion on the
compensated frames lies within a box of it (`SEARCH_BOXES` = 1) and beyond σ, is at least
`motion_dispute_min_ratio` (3) times the window's floor, and the detection's own average is at
most `motion_dispute_max_share` (0.5) of it; the peak is searched half a box farther out, so
`--csv-extra`'s motion columns hold peaks up to 1.5 boxes away. A dispute withholds the claim
only (the track is the same), until `withhold_verified_frames` (2) verified updates in a row.
So a wider "beside" can be replayed from one set of CSVs without tracking again: for each B in
[1, 1.5] the replay withholds as the tracker would and scores as `ellitrack eval` does (frames
vouching for a set whose true centre lies more than 2 px outside the ellipse, runs below honest
0.95, mean useful). At B = 1 it gives the runs as written (a check of the replay).

    python3 bench/motion_replay.py RUNS_DIR CLIPS_DIR B[,B...]

RUNS_DIR and CLIPS_DIR as for bench/withhold_replay.py.
"""
import math
import os
import signal
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from withhold_replay import load_runs, report, score  # noqa: E402

RATIO, SHARE, WITHHOLD = 3.0, 0.5, 2


def disputed(r, b):
    """Whether the row's motion peak disputes its detection with "beside" reaching b boxes."""
    try:
        peak, at, floor = float(r["motion_peak"]), float(r["motion_at"]), float(r["motion_floor"])
        dx, dy = float(r["motion_dx"]), float(r["motion_dy"])
        w, h = float(r["det_w"]), float(r["det_h"])
        sx, sy = float(r["strip_x"]), float(r["strip_y"])
    except (ValueError, KeyError):
        return False
    beside = abs(dx) <= b * w and abs(dy) <= b * h
    return peak >= RATIO * floor and at <= SHARE * peak and beside and not (abs(dx) <= sx and abs(dy) <= sy)


def replay(rows, gt, b):
    """(frames scored, vouching, vouching and held, useful) with "beside" at b boxes."""
    streak = math.inf

    def vouches(r):
        nonlocal streak
        findings = r["premise"].split("+") if r["premise"] else []
        status = r["status"]
        if status in ("init", "reset"):
            streak = math.inf
        elif disputed(r, b):
            streak = 0
        elif status == "update" and "verified" in findings:
            streak += 1
        # The runs already withhold for B = 1; a wider reach can only withhold more.
        return status not in ("uncertain", "lost") and not (b > 1.0 and status == "update" and streak < WITHHOLD)

    return score(rows, gt, vouches)


def main():
    if len(sys.argv) != 4:
        sys.exit("usage: python3 bench/motion_replay.py RUNS_DIR CLIPS_DIR B[,B...]")
    runs, clips, bs = sys.argv[1], sys.argv[2], [float(b) for b in sys.argv[3].split(",")]
    if any(not 1.0 <= b <= 1.5 for b in bs):
        sys.exit("motion_replay: B must lie in [1, 1.5] (the CSV holds peaks up to 1.5 boxes away)")
    loaded = load_runs("motion_replay", runs, clips, "motion_peak")
    for b in bs:
        report(f"B={b}", loaded, lambda rows, gt: replay(rows, gt, b))


if __name__ == "__main__":
    signal.signal(signal.SIGPIPE, signal.SIG_DFL)
    main()
