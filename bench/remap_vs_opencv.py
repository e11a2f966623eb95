#!/usr/bin/env python3
"""Map build and remap: rigcal (examples/remap_bench.rs) against OpenCV initUndistortRectifyMap + remap, in the
same run, on the same camera (pinhole-radtan5), rotation and new camera matrix, at 640x480 and 1920x1080.

Usage: python3 bench/remap_vs_opencv.py [REPEATS]   (from the repository root; builds the example in release)

Both tools use every core (rayon's pool for rigcal, OpenCV's own pool). Times are medians over REPEATS runs.
remap is timed twice: into a new output image each call, and into a reused output buffer (rigcal `remap_into`,
OpenCV `dst=`), as a video pipeline would. Also prints the largest difference between the two maps on a grid of
samples (both use pixel centres at integers; rigcal computes its maps in f32, OpenCV in double, so they agree to a
few 1e-4 px).
"""
import json
import os
import subprocess
import sys
import time

import cv2
import numpy as np


def median_ms(fn, repeats):
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t) * 1e3)
    return float(np.median(times))


def main():
    repeats = int(sys.argv[1]) if len(sys.argv) > 1 else 20
    env = dict(os.environ, CARGO_BUILD_JOBS=os.environ.get("CARGO_BUILD_JOBS", "1"))
    out = subprocess.run(
        ["cargo", "run", "--release", "-q", "--example", "remap_bench", "--", str(repeats)],
        check=True, capture_output=True, text=True, env=env).stdout
    print("| size | rigcal map ms | OpenCV map ms | rigcal remap ms | OpenCV remap f32 ms | OpenCV remap u8 ms | "
          "rigcal remap_into ms | OpenCV remap f32 dst= ms | max map diff px |")
    print("|---|---|---|---|---|---|---|---|---|")
    for line in out.splitlines():
        r = json.loads(line)
        w, h = r["width"], r["height"]
        fx, fy, cx, cy, k1, k2, p1, p2, k3 = r["params"]
        K = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1]], dtype=np.float64)
        dist = np.array([k1, k2, p1, p2, k3], dtype=np.float64)
        R = np.array(r["R"], dtype=np.float64)
        newK = np.array(r["K"], dtype=np.float64)
        build = lambda: cv2.initUndistortRectifyMap(K, dist, R, newK, (w, h), cv2.CV_32FC1)
        map_ms = median_ms(build, repeats)
        mx, my = build()
        img = ((np.arange(w * h, dtype=np.int64) * 7919) % 251).reshape(h, w)
        img32 = img.astype(np.float32)
        img8 = img.astype(np.uint8)
        remap32 = median_ms(lambda: cv2.remap(img32, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT), repeats)
        remap8 = median_ms(lambda: cv2.remap(img8, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT), repeats)
        dst32 = np.empty_like(img32)
        remap32_into = median_ms(lambda: cv2.remap(img32, mx, my, cv2.INTER_LINEAR, dst=dst32,
                                                   borderMode=cv2.BORDER_CONSTANT), repeats)
        diff = 0.0
        for u, v, x, y in r["samples"]:
            diff = max(diff, abs(mx[int(v), int(u)] - x), abs(my[int(v), int(u)] - y))
        print(f"| {w}x{h} | {r['map_ms']:.2f} | {map_ms:.2f} | {r['remap_ms']:.2f} | {remap32:.2f} | {remap8:.2f} | "
              f"{r['remap_into_ms']:.2f} | {remap32_into:.2f} | {diff:.2e} |")
    print(f"(rigcal threads: {r['threads']}, OpenCV threads: {cv2.getNumThreads()}, repeats {repeats})")


if __name__ == "__main__":
    main()
