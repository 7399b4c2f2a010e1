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
