#!/usr/bin/env python3
"""OpenCV's folder-to-calibration pipeline as users write it in Python, for bench/end_to_end_vs_opencv.sh.

Usage: python3 bench/opencv_pipeline.py DIR --board 9x6 --square 0.03 [--threads 2] [--prefix left]

cv2.imread (grey), findChessboardCorners (adaptive threshold + normalisation), cornerSubPix winSize (5,5)
(EPS + MAX_ITER, 30, 0.001), on a pool of --threads worker threads (OpenCV releases the GIL), then
calibrateCamera (default flags, 5 coefficients; --fisheye: cv2.fisheye.calibrate) with cv2.setNumThreads(--threads). Prints one JSON line:
{"images", "found", "rms_px", "seconds"} where seconds runs from the first imread to the end of
calibrateCamera (the interpreter's start and the imports excluded).
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import cv2
import numpy as np

EXT = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff"}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("dir")
    ap.add_argument("--board", required=True)
    ap.add_argument("--square", type=float, required=True)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--prefix", default="")
    ap.add_argument("--fisheye", action="store_true", help="cv2.fisheye.calibrate (4 coefficients) instead")
    a = ap.parse_args()
    cols, rows = (int(v) for v in a.board.lower().split("x"))
    files = sorted(str(f) for f in Path(a.dir).iterdir() if f.suffix.lower() in EXT and f.name.startswith(a.prefix))
    cv2.setNumThreads(a.threads)
    obj = np.zeros((cols * rows, 3), np.float32)
    obj[:, :2] = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2) * a.square
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.001)

    def detect(path: str):
        img = cv2.imread(path, cv2.IMREAD_GRAYSCALE)
        if img is None:
            return None, None
        ok, c = cv2.findChessboardCorners(img, (cols, rows), flags=flags)
        if not ok:
            return img.shape, None
        return img.shape, cv2.cornerSubPix(img, c, (5, 5), (-1, -1), crit)

    dropped = 0
    t0 = time.perf_counter()
    with ThreadPoolExecutor(max_workers=a.threads) as pool:
        results = list(pool.map(detect, files))
    shape = next(s for s, _ in results if s is not None)
    corners = [c for _, c in results if c is not None]
    size = (shape[1], shape[0])
    if a.fisheye:
        flags = cv2.fisheye.CALIB_RECOMPUTE_EXTRINSIC | cv2.fisheye.CALIB_FIX_SKEW
        objs = [obj.reshape(1, -1, 3).astype(np.float64)] * len(corners)
        imgs = [c.reshape(1, -1, 2).astype(np.float64) for c in corners]
        crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-10)

        def fisheye(keep):
            return cv2.fisheye.calibrate([objs[i] for i in keep], [imgs[i] for i in keep], size, None, None,
                                         flags=flags, criteria=crit)[0]

        # cv2.fisheye.calibrate can fail on a view whose corners reach far out (its initialisation drops them):
        # as users do, leave out the first view whose removal lets it run (counted in "dropped").
        keep = list(range(len(imgs)))
        try:
            rms = fisheye(keep)
        except cv2.error:
            rms = None
            for i in range(len(keep)):
                try:
                    rms = fisheye(keep[:i] + keep[i + 1:])
                    dropped = 1
                    break
                except cv2.error:
                    continue
            if rms is None:
                raise
    else:
        rms, *_ = cv2.calibrateCamera([obj] * len(corners), corners, size, None, None)
    seconds = time.perf_counter() - t0
    print(json.dumps({"images": len(files), "found": len(corners), "dropped": dropped, "rms_px": rms,
                      "seconds": seconds}))


if __name__ == "__main__":
    main()
