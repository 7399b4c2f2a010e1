"""The kind of pipeline users write by hand with Python/OpenCV, as a speed reference for
ellitrack: MOG2 background subtraction + morphology + largest contour + cv2.KalmanFilter +
drawing + VideoWriter. Usage: python reference_pipeline.py IN OUT.avi  (prints frames, seconds, fps)
"""
import sys
import time

import cv2
import numpy as np


def main(inp, outp):
    t0 = time.perf_counter()
    cap = cv2.VideoCapture(inp)
    if not cap.isOpened():
        raise SystemExit(f"{inp}: cannot open")
    fps = cap.get(cv2.CAP_PROP_FPS) or 25.0
    bg = cv2.createBackgroundSubtractorMOG2(history=100, varThreshold=25, detectShadows=False)
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (7, 7))
    kf = cv2.KalmanFilter(4, 2)
    dt = 1.0 / fps
    kf.transitionMatrix = np.array([[1, 0, dt, 0], [0, 1, 0, dt], [0, 0, 1, 0], [0, 0, 0, 1]], np.float32)
    kf.measurementMatrix = np.array([[1, 0, 0, 0], [0, 1, 0, 0]], np.float32)
    kf.processNoiseCov = np.eye(4, dtype=np.float32) * 1e-2
    kf.measurementNoiseCov = np.eye(2, dtype=np.float32) * 4.0
    writer = None
    n = 0
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        if writer is None:
            h, w = frame.shape[:2]
            writer = cv2.VideoWriter(outp, cv2.VideoWriter_fourcc(*"MJPG"), fps, (w, h))
        fg = bg.apply(frame)
        fg = cv2.morphologyEx(fg, cv2.MORPH_OPEN, kernel)
        contours, _ = cv2.findContours(fg, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        pred = kf.predict()
        if contours:
            x, y, bw, bh = cv2.boundingRect(max(contours, key=cv2.contourArea))
            kf.correct(np.array([[x + bw / 2], [y + bh / 2]], np.float32))
            cv2.rectangle(frame, (x, y), (x + bw, y + bh), (0, 0, 255), 2)
        cx, cy = float(kf.statePost[0, 0]), float(kf.statePost[1, 0])
        sx, sy = np.sqrt(9.21 * kf.errorCovPost[0, 0]), np.sqrt(9.21 * kf.errorCovPost[1, 1])
        cv2.ellipse(frame, (int(cx), int(cy)), (max(1, int(sx)), max(1, int(sy))), 0, 0, 360, (255, 255, 0), 2)
        cv2.putText(frame, f"frame {n + 1}", (5, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
        writer.write(frame)
        n += 1
    writer.release()
    secs = time.perf_counter() - t0
    print(f"{n} {secs:.3f} {n / secs:.1f}")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
