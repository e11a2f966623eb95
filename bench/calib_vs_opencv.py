#!/usr/bin/env python3
"""OpenCV's calibrateCamera on the corners rigcal's solve benchmark wrote, or on detections.

Usage:
    python3 bench/calib_vs_opencv.py corners CORNERS.json... [--repeat R] [--threads K]
        Times cv2.calibrateCamera (default flags: k1 k2 p1 p2 k3, no intrinsic guess) on the synthetic
        corners written by `cargo run --release --example bench_solve` (OUT/corners-N.json); prints one
        JSON line per file: {"tool": "opencv", "views", "ms" (median of R runs), "rms_px", "fx"}.
    python3 bench/calib_vs_opencv.py detections DETECTIONS.json --square S [--fix-k3] [--json OUT]
        Calibrates from a detection JSON (bench/opencv_detect.py or rigcal detect --json) with OpenCV and
        prints RMS and the camera matrix and distortion (the reference figures of docs/calibrate.md).
    python3 bench/calib_vs_opencv.py summary FILE
        "views | RMS | fx | fy | cx | cy" of a rigcal report.json or of a `detections --json` output.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time

import cv2
import numpy as np


def calibrate(obj, img, size, flags=0):
    return cv2.calibrateCamera(obj, img, size, None, None, flags=flags)


def run_corners(files, repeat):
    for path in files:
        with open(path, encoding="utf-8") as f:
            d = json.load(f)
        obj1 = np.array(d["object"], np.float32)
        obj = [obj1] * len(d["views"])
        img = [np.array(v, np.float32).reshape(-1, 1, 2) for v in d["views"]]
        size = (d["width"], d["height"])
        times = []
        for _ in range(repeat):
            t = time.perf_counter()
            rms, K, D, _, _ = calibrate(obj, img, size)
            times.append((time.perf_counter() - t) * 1e3)
        print(json.dumps({"tool": "opencv", "views": len(img), "ms": round(statistics.median(times), 3),
                          "rms_px": round(rms, 5), "fx": round(K[0, 0], 4), "threads": cv2.getNumThreads()}))


def run_detections(path, square, fix_k3, out):
    with open(path, encoding="utf-8") as f:
        d = json.load(f)
    cols, rows = d["board"]["cols"], d["board"]["rows"]
    grid = np.zeros((cols * rows, 3), np.float32)
    grid[:, :2] = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2) * square
    found = [i for i in d["images"] if i["found"]]
    img = [np.array(i["corners"], np.float32).reshape(-1, 1, 2) for i in found]
    size = (found[0]["width"], found[0]["height"])
    flags = cv2.CALIB_FIX_K3 if fix_k3 else 0
    rms, K, D, _, _ = calibrate([grid] * len(img), img, size, flags)
    res = {"views": len(img), "rms_px": rms, "fx": K[0, 0], "fy": K[1, 1], "cx": K[0, 2], "cy": K[1, 2],
           "dist": D.ravel().tolist()}
    print(json.dumps(res))
    if out:
        with open(out, "w", encoding="utf-8") as f:
            json.dump(res, f)


def summary(path):
    """One table row fragment: views | RMS | fx | fy | cx | cy, from a rigcal report or a `detections --json`."""
    with open(path, encoding="utf-8") as f:
        r = json.load(f)
    if "cameras" in r:
        p = r["cameras"][0]["params"]
        views = f"{r['views_used']}/{r['views_total']}"
    else:
        p, views = r, str(r["views"])
    print(f"{views} | {r['rms_px']:.4f} | {p['fx']:.2f} | {p['fy']:.2f} | {p['cx']:.2f} | {p['cy']:.2f}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("corners")
    c.add_argument("files", nargs="+")
    c.add_argument("--repeat", type=int, default=5)
    c.add_argument("--threads", type=int, default=1)
    dd = sub.add_parser("detections")
    dd.add_argument("file")
    dd.add_argument("--square", type=float, required=True)
    dd.add_argument("--fix-k3", action="store_true")
    dd.add_argument("--json")
    dd.add_argument("--threads", type=int, default=1)
    sm = sub.add_parser("summary")
    sm.add_argument("file")
    a = ap.parse_args()
    if a.cmd == "summary":
        summary(a.file)
        return 0
    cv2.setNumThreads(a.threads)
    if a.cmd == "corners":
        run_corners(a.files, a.repeat)
    else:
        run_detections(a.file, a.square, a.fix_k3, a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
