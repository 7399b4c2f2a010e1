#!/usr/bin/env python3
"""Summarise, or compare, run directories of bench/uav_reference.sh and bench/uav_variants.sh.

Each directory holds one `ellitrack eval --json` file per run (NAME.json). For each directory:
the runs, the frames vouching for a set that misses the truth (vouching frames x (1 - honest),
the figure the README's tables count), the runs below honest 0.95, mean success AUC and mean
useful. Given two directories (before, after), the same for the runs both hold, then every run
whose AUC, useful or misses differ.

    python3 bench/uav_compare.py DIR [AFTER_DIR]
"""
import json
import math
import os
import signal
import sys


def load(d):
    runs = {}
    for f in sorted(os.listdir(d)):
        if not f.endswith(".json"):
            continue
        with open(os.path.join(d, f)) as fh:
            m = json.load(fh)
        h = m["honest"]
        h = float("nan") if h is None else h
        v = m["vouching"]
        runs[f[:-5]] = {
            "auc": m["success_auc"],
            "honest": h,
            "useful": m["useful"],
            "misses": 0 if math.isnan(h) else round(v * (1 - h)),
        }
    if not runs:
        sys.exit(f"uav_compare: {d}: no eval JSON files")
    return runs


def summary(label, runs):
    n = len(runs)
    low = sorted(k for k, r in runs.items() if r["honest"] < 0.95)
    print(
        "%-28s runs %3d  vouching for a miss %4d  below honest 0.95 %2d  mean AUC %.3f  mean useful %.3f%s"
        % (
            label[-28:],
            n,
            sum(r["misses"] for r in runs.values()),
            len(low),
            sum(r["auc"] for r in runs.values()) / n,
            sum(r["useful"] for r in runs.values()) / n,
            ("  (" + ", ".join(low) + ")") if low else "",
        )
    )


def main():
    signal.signal(signal.SIGPIPE, signal.SIG_DFL)  # quiet when piped into head
    if len(sys.argv) not in (2, 3):
        sys.exit(__doc__.strip().splitlines()[-1].strip())
    a = load(sys.argv[1])
    if len(sys.argv) == 2:
        summary(sys.argv[1], a)
        return
    b = load(sys.argv[2])
    both = sorted(set(a) & set(b))
    if not both:
        sys.exit("uav_compare: the two directories share no run")
    summary(sys.argv[1], {k: a[k] for k in both})
    summary(sys.argv[2], {k: b[k] for k in both})
    for k in both:
        x, y = a[k], b[k]
        if x["misses"] != y["misses"] or abs(x["auc"] - y["auc"]) > 5e-4 or abs(x["useful"] - y["useful"]) > 5e-4:
            print(
                "  %-18s AUC %.3f -> %.3f  useful %.3f -> %.3f  misses %d -> %d  honest %.3f -> %.3f"
                % (k, x["auc"], y["auc"], x["useful"], y["useful"], x["misses"], y["misses"], x["honest"], y["honest"])
            )


if __name__ == "__main__":
    main()
