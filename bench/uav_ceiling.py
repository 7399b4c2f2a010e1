#!/usr/bin/env python3
"""How much of `useful` the boxes leave within reach: the ceilings of a premise monitor that knew
each frame's true centre error, for run directories of bench/uav_reference.sh (NAME.csv, made
with --csv-extra).

For every frame with ground truth, against the run's own box (the tracks as they are):
  within_sigma  the box's centre within σ (filter.sigma_px + sigma_rel × side, per axis) of the
                true centre: the frames a monitor could vouch for at σ itself;
  sized_sqrt2   a bound sized to the frame's actual error (per axis the larger of |error| and
                σ) whose drawn ellipse — the least one around the strips' box, √2 × each
                half-width — is no larger than the true box: the most `useful` any monitor could
                reach with these boxes;
  sized_drawn   the same with the drawn ellipse as large as this run's own (its median ratio of
                the ellipse's half-width to the strip's over the frames that updated);
  useful        the run's own (eval's definition, from its NAME.json).
The gap between `useful` and `within_sigma` is the monitor's (frames it cannot vouch for or
draws too large); between `within_sigma` and `sized_*` it is the bound's (frames whose error
exceeds σ but whose box would still hold a bound that large).

    python3 bench/uav_ceiling.py DIR [--gt-root DATA]   (DATA: ../shared/data beside the repository)
"""
import csv
import json
import math
import os
import statistics
import sys

SIGMA_PX, SIGMA_REL = 1.0, 0.12  # src/default_config.toml, [filter]


def groundtruth(path):
    out = []
    with open(path) as fh:
        for line in fh:
            parts = [p for p in line.replace("\t", ",").replace(" ", ",").split(",") if p.strip()]
            try:
                x, y, w, h = map(float, parts)
                out.append((x, y, w, h) if w > 0 and h > 0 else None)
            except ValueError:
                out.append(None)
    return out


def gt_path(root, name):
    if name == "car1":
        return os.path.join(root, "otb-car1", "groundtruth_rect.txt")
    return os.path.join(root, "uav", name, "groundtruth_rect.txt")


def ceilings(csv_path, gt):
    rows = list(csv.DictReader(open(csv_path)))
    ratios = []
    for r in rows:
        if r["status"] == "update" and r.get("strip_x") and r.get("strip_y"):
            sx, sy = float(r["strip_x"]), float(r["strip_y"])
            if sx > 0 and sy > 0:
                ratios.append(math.sqrt(float(r["ell_sxx"])) / sx)
                ratios.append(math.sqrt(float(r["ell_syy"])) / sy)
    drawn = statistics.median(ratios) if ratios else math.sqrt(2.0)
    n = within = sq = dr = 0
    for r, g in zip(rows, gt):
        if g is None or not r["box_w"]:
            continue
        n += 1
        bx, by, bw, bh = (float(r[k]) for k in ("box_x", "box_y", "box_w", "box_h"))
        ex = abs(bx + bw / 2 - g[0] - g[2] / 2)
        ey = abs(by + bh / 2 - g[1] - g[3] / 2)
        sx, sy = SIGMA_PX + SIGMA_REL * bw, SIGMA_PX + SIGMA_REL * bh
        within += ex <= sx and ey <= sy
        area = math.pi * max(ex, sx) * max(ey, sy)
        sq += 2.0 * area <= g[2] * g[3]
        dr += drawn * drawn * area <= g[2] * g[3]
    return n, within / n, sq / n, dr / n, drawn


def main():
    args = sys.argv[1:]
    root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "shared", "data")
    if "--gt-root" in args:
        i = args.index("--gt-root")
        root = args[i + 1]
        del args[i : i + 2]
    if len(args) != 1:
        sys.exit(__doc__)
    d = args[0]
    names = sorted(f[:-4] for f in os.listdir(d) if f.endswith(".csv"))
    print("%-10s %6s %8s %8s %8s %8s %6s" % ("sequence", "frames", "useful", "within_σ", "sized√2", "sized", "drawn"))
    seven = []
    for name in names:
        gp = gt_path(root, name)
        if not os.path.exists(gp):
            continue
        n, w, s, dr, k = ceilings(os.path.join(d, name + ".csv"), groundtruth(gp))
        useful = json.load(open(os.path.join(d, name + ".json")))["useful"]
        print("%-10s %6d %8.3f %8.3f %8.3f %8.3f %6.2f" % (name, n, useful, w, s, dr, k))
        if name != "car1":
            seven.append((useful, w, s, dr))
    if seven:
        m = [statistics.mean(c) for c in zip(*seven)]
        print("%-10s %6s %8.3f %8.3f %8.3f %8.3f" % ("mean", "", *m))


if __name__ == "__main__":
    main()
