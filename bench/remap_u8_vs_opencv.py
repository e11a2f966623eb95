#!/usr/bin/env python3
"""Bilinear remap of 8-bit (and f32) images: rigcal (examples/remap_u8_bench.rs) against OpenCV cv2.remap with
float32 maps (INTER_LINEAR, BORDER_CONSTANT), in the same run, on the same camera (pinhole-radtan5, a small rotation
and a new camera matrix), one thread and every thread.

Usage: python3 bench/remap_u8_vs_opencv.py [WxH] [REPEATS] [ROUNDS]   (from the repository root; builds the
example in release; default 1920x1080, 30 repeats, 5 rounds)

Each round runs the rigcal example (REPEATS calls of each variant) and then the same calls of OpenCV, so that both
see the same machine (on a shared machine the memory bandwidth at 1920x1080 drifts by a factor of several). A
variant's figure is the median over the rounds of each round's median, with the range of the round medians. Calls
write into a new output image ("new") or a reused one (rigcal `*_into`, OpenCV `dst=`).

Also compares the two u8 outputs where the map is inside the source's pixel centres (`[0, W-1] x [0, H-1]`):
OpenCV quantises the interpolation weights to 1/32 pixel, rigcal interpolates in f32 and rounds half away from zero.
(In the outer half pixel of the source the border rules differ: OpenCV blends with the border value, rigcal
extends the edge pixels by half a pixel.)
"""
import json
import os
import subprocess
import sys
import tempfile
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
    size = sys.argv[1] if len(sys.argv) > 1 else "1920x1080"
    repeats = int(sys.argv[2]) if len(sys.argv) > 2 else 30
    rounds = int(sys.argv[3]) if len(sys.argv) > 3 else 5
    env = dict(os.environ, CARGO_BUILD_JOBS=os.environ.get("CARGO_BUILD_JOBS", "1"))
    subprocess.run(["cargo", "build", "--release", "-q", "--example", "remap_u8_bench"], check=True, env=env)
    target = os.environ.get("CARGO_TARGET_DIR", "target")
    exe = os.path.join(target, "release", "examples", "remap_u8_bench")
    ours_t, cv_t = {}, {}
    default_threads = cv2.getNumThreads()
    with tempfile.TemporaryDirectory() as tmp:
        raw = os.path.join(tmp, "out.u8")
        for _ in range(rounds):
            r = json.loads(subprocess.run([exe, size, str(repeats), raw], check=True, capture_output=True,
                                          text=True).stdout)
            for k, v in r["times"].items():
                ours_t.setdefault(k.replace("_ms", ""), []).append(v)
            w, h = r["width"], r["height"]
            fx, fy, cx, cy, k1, k2, p1, p2, k3 = r["params"]
            K = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1]], dtype=np.float64)
            dist = np.array([k1, k2, p1, p2, k3], dtype=np.float64)
            mx, my = cv2.initUndistortRectifyMap(K, dist, np.array(r["R"]), np.array(r["K"]), (w, h), cv2.CV_32FC1)
            img8 = ((np.arange(w * h, dtype=np.int64) * 7919) % 251).reshape(h, w).astype(np.uint8)
            img32 = img8.astype(np.float32)
            for threads, tag in [(1, "1t"), (default_threads, "allt")]:
                cv2.setNumThreads(threads)
                for name, img in [("u8", img8), ("f32", img32)]:
                    dst = np.empty_like(img)
                    cv_t.setdefault(f"{name}_new_{tag}", []).append(median_ms(
                        lambda: cv2.remap(img, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT), repeats))
                    cv_t.setdefault(f"{name}_into_{tag}", []).append(median_ms(
                        lambda: cv2.remap(img, mx, my, cv2.INTER_LINEAR, dst=dst, borderMode=cv2.BORDER_CONSTANT),
                        repeats))
            cv2.setNumThreads(default_threads)
        ours = np.fromfile(raw, dtype=np.uint8).reshape(h, w)
    theirs = cv2.remap(img8, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)

    def fmt(v):
        return f"{np.median(v):.3f} ({min(v):.3f}-{max(v):.3f})"

    print(f"| {w}x{h}: ms, median of {rounds} rounds of {repeats} (range) | rigcal 1 thread | OpenCV 1 thread | "
          f"rigcal {r['threads']} threads | OpenCV {default_threads} threads |")
    print("|---|---|---|---|---|")
    for name in ["u8", "f32"]:
        for kind in ["new", "into"]:
            print(f"| {name} {kind} | {fmt(ours_t[f'{name}_{kind}_1t'])} | {fmt(cv_t[f'{name}_{kind}_1t'])} | "
                  f"{fmt(ours_t[f'{name}_{kind}_allt'])} | {fmt(cv_t[f'{name}_{kind}_allt'])} |")
    inner = (mx >= 0) & (mx <= w - 1) & (my >= 0) & (my <= h - 1)
    d = np.abs(ours.astype(np.int32) - theirs.astype(np.int32))[inner]
    print(f"u8 outputs where the map is inside the source's pixel centres ({inner.mean() * 100:.1f} % of pixels): "
          f"largest difference {d.max()} grey levels, {np.mean(d > 0) * 100:.2f} % of them differ, mean {d.mean():.4f}")


if __name__ == "__main__":
    main()
