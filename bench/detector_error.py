"""The detector's per-axis centre error against ground truth, by target size: what the strip
half-width sigma = sigma_px + sigma_rel * side must cover (DESIGN.md section 3, the README's "How
the bounds were set").

Usage: python3 detector_error.py SIGMA_PX SIGMA_REL GT.txt:EST.csv [GT.txt:EST.csv ...]

Each EST.csv is an ellitrack per-frame CSV; its det_* columns are the accepted detections (the
initial box is left out). The x error is binned by the true width, the y error by the true
height, in half-octave bins of that side. Prints, per bin, the number of errors, their 99th
percentile and maximum, and sigma at the bin's smallest side.
"""
import csv
import math
import re
import sys


def read_gt(path):
    out = []
    for line in open(path):
        if line.strip():
            out.append([float(v) for v in re.split(r"[,\t ]+", line.strip())])
    return out


def main():
    sigma_px, sigma_rel = float(sys.argv[1]), float(sys.argv[2])
    bins = {}
    for pair in sys.argv[3:]:
        gt_path, est_path = pair.split(":")
        gt = read_gt(gt_path)
        for i, r in enumerate(csv.DictReader(open(est_path))):
            if not r["det_x"] or r["status"] == "init" or i >= len(gt):
                continue
            x, y, w, h = gt[i]
            det_cx = float(r["det_x"]) + float(r["det_w"]) / 2
            det_cy = float(r["det_y"]) + float(r["det_h"]) / 2
            for err, side in ((abs(det_cx - x - w / 2), w), (abs(det_cy - y - h / 2), h)):
                b = math.floor(2 * math.log2(max(side, 1.0))) / 2
                bins.setdefault(b, []).append((err, side))
    print("%-13s %6s %7s %7s %9s" % ("side (px)", "n", "p99", "max", "sigma"))
    worst = 0.0
    for b in sorted(bins):
        errs = sorted(e for e, _ in bins[b])
        smallest = min(s for _, s in bins[b])
        sigma = sigma_px + sigma_rel * smallest
        p99 = errs[min(len(errs) - 1, int(0.99 * len(errs)))]
        worst = max(worst, p99 / sigma)
        print("%5.1f-%-7.1f %6d %7.2f %7.2f %9.2f" % (2**b, 2 ** (b + 0.5), len(errs), p99, errs[-1], sigma))
    print("largest p99 / sigma over the bins: %.2f" % worst)


if __name__ == "__main__":
    main()
