"""OpenCV contrib trackers (CSRT, KCF, MOSSE, MIL, MedianFlow) one-pass on an OTB-style sequence,
as an accuracy and speed reference for ellitrack. Each tracker is initialised on frame 1 with
ground-truth line 1 and never re-initialised; a decode-only pass is timed in the same run so
speeds can be read as ratios. Writes OUTDIR/<name>.csv in ellitrack's estimate CSV format (score
them with `ellitrack eval --gt GT --est OUTDIR/<name>.csv`) and prints one line per tracker.
Usage: python otb_reference.py CLIP GT OUTDIR
"""
import csv
import math
import os
import re
import sys
import time

import cv2

HEADER = ("frame,time_s,status,det_x,det_y,det_w,det_h,est_x,est_y,est_vx,est_vy,"
          "box_x,box_y,box_w,box_h,ell_cx,ell_cy,ell_sxx,ell_sxy,ell_syy").split(",")
# name -> (module attribute path, legacy API?). Legacy trackers take float boxes, others ints.
TRACKERS = {
    "csrt": ("TrackerCSRT_create", False),
    "kcf": ("TrackerKCF_create", False),
    "mosse": ("legacy.TrackerMOSSE_create", True),
    "mil": ("TrackerMIL_create", False),
    "medianflow": ("legacy.TrackerMedianFlow_create", True),
}
BLOCK = 100  # frames per block in the CSRT scale report


def read_gt(path):
    """One x,y,w,h line per frame; a line with a non-positive size or non-numbers is None
    (as ellitrack's read_groundtruth)."""
    out = []
    for line in open(path):
        if not line.strip():
            continue
        try:
            x, y, w, h = (float(p) for p in re.split(r"[,\t ]+", line.strip()))
        except ValueError:
            out.append(None)
            continue
        out.append((x, y, w, h) if w > 0 and h > 0 and all(map(math.isfinite, (x, y))) else None)
    return out


def frames(clip):
    cap = cv2.VideoCapture(clip)
    if not cap.isOpened():
        raise SystemExit(f"{clip}: cannot open")
    while True:
        ok, frame = cap.read()
        if not ok:
            return
        yield frame


def decode_only(clip):
    t0 = time.perf_counter()
    n = sum(1 for _ in frames(clip))
    return n, n / (time.perf_counter() - t0)


def make(attr):
    obj = cv2
    for part in attr.split("."):
        obj = getattr(obj, part, None)
        if obj is None:
            return None
    return obj()


def iou(a, b):
    ix = max(0.0, min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1]))
    inter = ix * iy
    union = a[2] * a[3] + b[2] * b[3] - inter
    return inter / union if union > 0 else 0.0


def centre_error(a, b):
    return math.hypot(a[0] + a[2] / 2 - b[0] - b[2] / 2, a[1] + a[3] / 2 - b[1] - b[3] / 2)


def metrics(gt, boxes):
    """OTB one-pass over frames with valid ground truth; a lost frame has IoU 0 and infinite
    error. The mean centre error is over frames with a box, as `ellitrack eval` computes it."""
    pairs = [(g, boxes[i] if i < len(boxes) else None) for i, g in enumerate(gt) if g is not None]
    errs = [centre_error(b, g) if b else math.inf for g, b in pairs]
    ious = [iou(b, g) if b else 0.0 for g, b in pairs]
    n = len(pairs)
    prec = sum(e <= 20 for e in errs) / n
    auc = sum(sum(v > k * 0.05 for v in ious) / n for k in range(21)) / 21
    finite = [e for e in errs if math.isfinite(e)]
    mce = sum(finite) / len(finite) if finite else math.nan
    return auc, prec, mce


def run(tracker, legacy, clip, init):
    """Decode + track the whole clip; returns the per-frame boxes (None when lost) and seconds."""
    boxes = []
    t0 = time.perf_counter()
    for i, frame in enumerate(frames(clip)):
        if i == 0:
            tracker.init(frame, tuple(map(float, init)) if legacy else tuple(round(v) for v in init))
            boxes.append(tuple(init))
            continue
        ok, box = tracker.update(frame)
        boxes.append(tuple(float(v) for v in box) if ok else None)
    return boxes, time.perf_counter() - t0


def write_csv(path, boxes, fps):
    f3 = lambda v: f"{v:.3f}"
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(HEADER)
        for i, b in enumerate(boxes):
            head = [i + 1, f"{i / fps:.6f}"]
            if b is None:
                w.writerow(head + ["lost"] + [""] * (len(HEADER) - 3))
            else:
                x, y, bw, bh = b
                box = [f3(x), f3(y), f3(bw), f3(bh)]
                w.writerow(head + ["update"] + box + [f3(x + bw / 2), f3(y + bh / 2), 0, 0] + box + [""] * 5)


def block_report(gt, boxes):
    """Per BLOCK frames: mean centre error and mean box-area / true-box-area (tracked frames)."""
    print(f"\ncsrt per {BLOCK}-frame block (frames with a box and valid ground truth)")
    print(f"{'frames':>11} {'tracked':>7} {'centre err px':>13} {'area / gt area':>14}")
    for s in range(0, len(gt), BLOCK):
        pairs = [(g, b) for g, b in zip(gt[s:s + BLOCK], boxes[s:s + BLOCK]) if g and b]
        if not pairs:
            print(f"{s + 1:>5}-{min(s + BLOCK, len(gt)):<5} {0:>7}")
            continue
        err = sum(centre_error(b, g) for g, b in pairs) / len(pairs)
        area = sum(b[2] * b[3] / (g[2] * g[3]) for g, b in pairs) / len(pairs)
        print(f"{s + 1:>5}-{min(s + BLOCK, len(gt)):<5} {len(pairs):>7} {err:>13.1f} {area:>14.2f}")


def main(clip, gt_path, outdir):
    gt = read_gt(gt_path)
    if not gt or gt[0] is None:
        raise SystemExit(f"{gt_path}: line 1 must be a valid x,y,w,h box")
    os.makedirs(outdir, exist_ok=True)
    cap = cv2.VideoCapture(clip)
    fps = cap.get(cv2.CAP_PROP_FPS) or 30.0
    cap.release()

    # Decode-only before and after the trackers (the machines are noisy); ratios use the mean.
    n, decode_before = decode_only(clip)
    rows, boxes_by_name = [], {}
    for name, (attr, legacy) in TRACKERS.items():
        tracker = make(attr)
        if tracker is None:
            rows.append(f"{name:<11} unavailable (cv2.{attr} missing)")
            continue
        boxes, secs = run(tracker, legacy, clip, gt[0])
        write_csv(os.path.join(outdir, f"{name}.csv"), boxes, fps)
        boxes_by_name[name] = boxes
        rows.append((name, *metrics(gt, boxes), sum(b is None for b in boxes), len(boxes) / secs))
    _, decode_after = decode_only(clip)
    decode_fps = (decode_before + decode_after) / 2

    print(f"{clip}: {n} frames, {len(gt)} ground-truth lines, OpenCV {cv2.__version__}")
    print(f"decode-only {decode_fps:.1f} fps (before {decode_before:.1f}, after {decode_after:.1f})")
    print(f"{'tracker':<11} {'AUC':>6} {'P@20':>6} {'mean err':>9} {'lost':>5} {'fps':>8} {'/decode':>8}")
    for r in rows:
        if isinstance(r, str):
            print(r)
            continue
        name, auc, prec, mce, lost, tfps = r
        print(f"{name:<11} {auc:6.3f} {prec:6.3f} {mce:9.2f} {lost:5d} {tfps:8.1f} {tfps / decode_fps:8.3f}")
    if "csrt" in boxes_by_name:
        block_report(gt, boxes_by_name["csrt"])


if __name__ == "__main__":
    if len(sys.argv) != 4:
        raise SystemExit(__doc__)
    main(*sys.argv[1:])
