# Makes the two-video-stream fixtures of tests/data (8 frames each, 64x48; stream 0 dark grey,
# stream 1 bright), and a one-stream mp4 for contrast. Run: python two.py OUTDIR (needs PyAV).
import av, numpy as np, sys, os
def make(path, n_streams, codec="mpeg4"):
    out = av.open(path, "w")
    streams = [out.add_stream(codec, rate=10) for _ in range(n_streams)]
    for s in streams:
        s.width, s.height, s.pix_fmt = 64, 48, "yuv420p"
    for k in range(8):
        for i, s in enumerate(streams):
            f = av.VideoFrame.from_ndarray(np.full((48, 64, 3), 40 + 160 * i, np.uint8), format="rgb24")
            for p in s.encode(f): out.mux(p)
    for s in streams:
        for p in s.encode(): out.mux(p)
    out.close()
d = sys.argv[1]
for ext in ("mkv", "mp4", "avi"):
    make(os.path.join(d, f"two_streams.{ext}"), 2)
make(os.path.join(d, "one_stream.mp4"), 1)

# vfr.mp4: 30 frames, 64x48, stamped at 10 fps for 10 frames and then 5 fps (a variable frame
# rate): frame 30's own time is 0.9 + 20 × 0.2 = 4.9 s, not 29 / 10 = 2.9 s.
out = av.open(os.path.join(d, "vfr.mp4"), "w")
s = out.add_stream("mpeg4", rate=10)
s.width, s.height, s.pix_fmt = 64, 48, "yuv420p"
from fractions import Fraction
s.time_base = Fraction(1, 1000)
t = 0
for k in range(30):
    f = av.VideoFrame.from_ndarray(np.full((48, 64, 3), 60 + 4 * k, np.uint8), format="rgb24")
    f.pts, f.time_base = t, Fraction(1, 1000)
    for p in s.encode(f): out.mux(p)
    t += 100 if k < 9 else 200
for p in s.encode(): out.mux(p)
out.close()
