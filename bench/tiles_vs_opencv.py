#!/usr/bin/env python3
"""Seed 000's tiled maps against dense maps and OpenCV, in one run (issue 9, item 4).

Usage: python3 bench/tiles_vs_opencv.py [REPEATS]   (from the repository root; needs ../shared/data or $RIGCAL_DATA)

1. Calibrates ../shared/data/ros-fisheye-8x6/mono with rigcal (Kannala-Brandt, 8x6, 39 mm squares).
2. Runs examples/tiles_bench.rs on a 1920x1080 perspective view of 120 degrees (R = identity) with a 0.05 px bound:
   the tiled map (automatic order and tile size), its error at every output pixel against the exact model, its
   memory, and median times, on one thread and on every thread, of the exact dense build, the fast dense build,
   the tiled build and remap through the dense and the tiled map.
3. Times OpenCV's cv2.fisheye.initUndistortRectifyMap (CV_32FC1 and CV_16SC2) and cv2.remap (float32 and uint8
   images; the float maps and the fixed-point maps) for the same camera, R and new K, on one thread
   (cv2.setNumThreads(1)) and on every thread, in the same run.
4. Compares rigcal's tiled map (`rigcal view --map-out`) with OpenCV's float map: the largest difference tells
   whether both tools compute the same model.
"""
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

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
    repeats = int(sys.argv[1]) if len(sys.argv) > 1 else 21
    data = Path(os.environ.get("RIGCAL_DATA", "../shared/data"))
    images = data / "ros-fisheye-8x6" / "mono"
    if not images.is_dir():
        print(f"skipped: {images} not found (set RIGCAL_DATA)")
        return
    env = dict(os.environ, CARGO_BUILD_JOBS=os.environ.get("CARGO_BUILD_JOBS", "1"))
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "rigcal-cli"], check=True, env=env)
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "rigcal", "--example", "tiles_bench"], check=True, env=env)
    tmp = Path(tempfile.mkdtemp(prefix="tiles_bench"))
    calib = tmp / "ros_kb.yaml"
    subprocess.run(["target/release/rigcal", "calibrate", str(images), "--board", "8x6", "--square", "0.039",
                    "--model", "kannala-brandt", "-o", str(calib)], check=True, capture_output=True)
    w, h, fov, bound = 1920, 1080, 120.0, 0.05
    out = subprocess.run(["target/release/examples/tiles_bench", str(calib), "cam0", str(fov), f"{w}x{h}",
                          str(bound), str(repeats)], check=True, capture_output=True, text=True).stdout
    r = json.loads(out)
    subprocess.run(["target/release/rigcal", "view", str(calib), "--fov", str(fov), "--size", f"{w}x{h}",
                    "--max-error", str(bound), "--report", str(tmp / "view.json"), "--map-out", str(tmp / "map.npy")],
                   check=True, capture_output=True)
    ours = np.load(tmp / "map.npy")
    fx, fy, cx, cy, k1, k2, k3, k4 = r["params"]
    K = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1]], dtype=np.float64)
    D = np.array([k1, k2, k3, k4], dtype=np.float64)
    R = np.array(r["view"]["R"], dtype=np.float64)
    P = np.array(r["view"]["K"], dtype=np.float64)
    sw, sh = r["width"], r["height"]
    img = ((np.arange(sw * sh, dtype=np.int64) * 7919) % 251).reshape(sh, sw)
    img8, img32 = img.astype(np.uint8), img.astype(np.float32)
    mx, my = cv2.fisheye.initUndistortRectifyMap(K, D, R, P, (w, h), cv2.CV_32FC1)
    diff = np.hypot(ours[..., 0] - mx, ours[..., 1] - my)
    print(f"camera: rigcal Kannala-Brandt of {images} ({sw}x{sh}); view {w}x{h}, {fov} deg, bound {bound} px")
    print(f"rigcal tiles vs OpenCV fisheye map: max {np.nanmax(diff):.2e} px, mean {np.nanmean(diff):.2e} px\n")
    print("| threads | tiles (grid, order) | max error px | rms px | tiles bytes | dense bytes | rigcal tiled build ms | "
          "rigcal exact dense ms | rigcal fast dense ms | OpenCV map f32 ms | OpenCV map 16SC2 ms | rigcal remap tiled ms | "
          "rigcal remap dense ms | OpenCV remap f32 img ms | rigcal remap tiled u8 ms | rigcal remap dense u8 ms | "
          "OpenCV remap u8 img ms | OpenCV remap u8 fixed-point ms |")
    print("|" + "---|" * 18)
    ncores = cv2.getNumberOfCPUs()
    for run in r["runs"]:
        cv2.setNumThreads(1 if run["threads"] == 1 else ncores)
        map32 = median_ms(lambda: cv2.fisheye.initUndistortRectifyMap(K, D, R, P, (w, h), cv2.CV_32FC1), repeats)
        map16 = median_ms(lambda: cv2.fisheye.initUndistortRectifyMap(K, D, R, P, (w, h), cv2.CV_16SC2), repeats)
        m1, m2 = cv2.fisheye.initUndistortRectifyMap(K, D, R, P, (w, h), cv2.CV_16SC2)
        rem32 = median_ms(lambda: cv2.remap(img32, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT), repeats)
        rem8 = median_ms(lambda: cv2.remap(img8, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT), repeats)
        rem8f = median_ms(lambda: cv2.remap(img8, m1, m2, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT), repeats)
        print(f"| {run['threads']} | {run['grid'][0]}x{run['grid'][1]} of {run['tile']} px, order {run['order']} | "
              f"{run['max_error_px']:.4f} | {run['rms_error_px']:.4f} | {run['memory_bytes']} | {run['dense_memory_bytes']} | "
              f"{run['tiled_build_ms']:.2f} | {run['exact_dense_build_ms']:.1f} | {run['fast_dense_build_ms']:.2f} | "
              f"{map32:.2f} | {map16:.2f} | {run['remap_tiled_ms']:.2f} | {run['remap_dense_ms']:.2f} | {rem32:.2f} | "
              f"{run['remap_tiled_u8_ms']:.2f} | {run['remap_dense_u8_ms']:.2f} | {rem8:.2f} | {rem8f:.2f} |")
    run = r["runs"][0]
    print(f"\nminimax fit (same grid and order, 1 thread): max {run['minimax_max_error_px']:.4f} px, "
          f"rms {run['minimax_rms_error_px']:.4f} px, build {run['minimax_build_ms']:.1f} ms; "
          f"automatic choice {run['tiled_select_ms']:.1f} ms")


if __name__ == "__main__":
    main()
