#!/usr/bin/env python3
"""Time OpenCV and `sightline bench segment` on the same 1024x768 frame, in the same run.

Setup (once):  python3 -m venv /work/venv && /work/venv/bin/pip install numpy opencv-python-headless
               cargo build --release            # builds target/release/sightline
Run:           /work/venv/bin/python scripts/segment_compare.py [--iterations 200] [--range H,S,V:H,S,V]

The frame is data/opencv-color-samples/baboon_decoded.png upscaled to 1024x768 by nearest
neighbour (source pixel (x*512//1024, y*512//768)), exactly as `sightline bench segment
--resize 1024x768` builds it. OpenCV runs single-threaded (cv2.setNumThreads(1)):
  threshold+moments            = cvtColor(BGR2HSV) + inRange + moments(binaryImage=True)
  threshold+moments+components = the above + connectedComponentsWithStats(connectivity=8)
Both sides report the median time per frame over the same number of iterations.
"""
import argparse
import json
import os
import subprocess
import sys
import time

import cv2
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
IMAGE = os.path.join(ROOT, "data", "opencv-color-samples", "baboon_decoded.png")


def frame(w=1024, h=768):
    img = cv2.imread(IMAGE, cv2.IMREAD_COLOR)
    sh, sw = img.shape[:2]
    ys = (np.arange(h) * sh) // h
    xs = (np.arange(w) * sw) // w
    return np.ascontiguousarray(img[ys][:, xs])


def median_ns(f, iterations):
    for _ in range(3):
        f()
    ts = []
    for _ in range(iterations):
        t = time.perf_counter_ns()
        f()
        ts.append(time.perf_counter_ns() - t)
    ts.sort()
    return ts[len(ts) // 2]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--iterations", type=int, default=200)
    ap.add_argument("--range", default="95,60,60:125,255,255")
    ap.add_argument("--sightline", default=os.path.join(ROOT, "target", "release", "sightline"))
    a = ap.parse_args()
    lo, hi = (np.array([int(v) for v in p.split(",")], np.uint8) for p in a.range.split(":"))
    if lo[0] > hi[0]:
        sys.exit("use a non-wrapping range here (OpenCV would need two inRange calls)")
    cv2.setNumThreads(1)
    img = frame()
    px = img.shape[0] * img.shape[1]

    def tm():
        hsv = cv2.cvtColor(img, cv2.COLOR_BGR2HSV)
        m = cv2.inRange(hsv, lo, hi)
        return cv2.moments(m, binaryImage=True), m

    def tc():
        _, m = tm()
        return cv2.connectedComponentsWithStats(m, connectivity=8)

    res = {"opencv": {"version": cv2.__version__}}
    # For reference: the conversion alone (sightline's segmentation never converts pixels;
    # its `convert_to_hsv` is timed by `cargo bench -p sightline-vision --bench segment`).
    res["opencv"]["cvtColor_ns_per_frame"] = median_ns(lambda: cv2.cvtColor(img, cv2.COLOR_BGR2HSV), a.iterations)
    for name, f in (("threshold+moments", tm), ("threshold+moments+components", tc)):
        ns = median_ns(f, a.iterations)
        res["opencv"][name] = {"ns_per_frame": ns, "mpx_per_s": round(px / ns * 1e3, 1)}
    if os.path.exists(a.sightline):
        out = subprocess.run(
            [a.sightline, "bench", "segment", IMAGE, "--resize", "1024x768", "--range", a.range,
             "--iterations", str(a.iterations), "--json"],
            check=True, capture_output=True, text=True).stdout
        res["sightline"] = json.loads(out)
        # Same mask? Compare the counts of the two implementations on this frame.
        m, _ = tm()
        res["opencv"]["count"] = int(m["m00"])
        res["same_count"] = res["opencv"]["count"] == res["sightline"]["count"]
    else:
        res["sightline"] = f"not found: {a.sightline} (run cargo build --release)"
    print(json.dumps(res, indent=1))
    if isinstance(res["sightline"], dict):
        for name in ("threshold+moments", "threshold+moments+components"):
            o, s = res["opencv"][name], res["sightline"][name]
            print(f"{name:30s} OpenCV {o['ns_per_frame'] / 1e6:7.3f} ms ({o['mpx_per_s']:7.1f} Mpx/s)"
                  f"   sightline {s['ns_per_frame'] / 1e6:7.3f} ms ({s['mpx_per_s']:7.1f} Mpx/s)"
                  f"   speed-up {o['ns_per_frame'] / s['ns_per_frame']:.2f}x")


if __name__ == "__main__":
    main()
