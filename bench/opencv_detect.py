#!/usr/bin/env python3
"""Run OpenCV's checkerboard detector on the images rigcal's detector is run on.

Usage:
    python3 bench/opencv_detect.py <folder or files...> --board 9x6
        [--sb] [--win 23] [--json out.json] [--truth ground_truth.json]
        [--repeat N] [--threads K] [-v]

--board COLSxROWS   inner corners (columns x rows), as for `rigcal detect`.
default (classic)   cv2.findChessboardCorners(ADAPTIVE_THRESH | NORMALIZE_IMAGE),
                    then cv2.cornerSubPix with a win x win window
                    (half-size win//2) and criteria (EPS + MAX_ITER, 30, 0.001).
--sb                cv2.findChessboardCornersSB(ACCURACY | EXHAUSTIVE), no cornerSubPix.
--repeat N          run the detection N times per image, report the median time.
--threads K         cv2.setNumThreads(K); default 1 (single thread, as rigcal --threads 1).
--json PATH         write detections in rigcal's detection schema:
                    {"board":{"cols":C,"rows":R},"images":[{"file","width","height",
                     "found","corners":[[u,v],...],"ms"}]}
--truth PATH        score against a `rigcal synth` ground_truth.json (or its folder)
                    with bench/corner_error.py's scoring.

Folders are scanned (not recursively) for png jpg jpeg gif bmp tif tiff (any case);
all images are processed in sorted order.  Images are loaded as 8-bit grey with
cv2.imread; if that fails (e.g. a GIF OpenCV cannot read) PIL is tried when
installed, else the image is skipped with a notice.  The time ("ms") covers the
detection (and cornerSubPix), not image loading.  OpenCV's pixel convention
(centre of the top-left pixel is (0,0)) is the same as rigcal's, so corners are
written unchanged.  One untimed detection on the first image warms OpenCV up.

Prints one summary line: found X/N, median ms (and corner error with --truth).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import corner_error  # noqa: E402  (bench/corner_error.py)

IMAGE_EXTENSIONS = {".png", ".jpg", ".jpeg", ".gif", ".bmp", ".tif", ".tiff"}


def parse_board(text: str) -> tuple[int, int]:
    try:
        c, r = text.lower().split("x")
        cols, rows = int(c), int(r)
    except ValueError:
        raise argparse.ArgumentTypeError(f"board must be COLSxROWS, e.g. 9x6, not {text!r}")
    if cols < 2 or rows < 2:
        raise argparse.ArgumentTypeError("board needs at least 2x2 inner corners")
    return cols, rows


def collect_images(inputs: list[str]) -> list[str]:
    """Expand folders (non-recursive) to their image files; return sorted paths."""
    files = []
    for item in inputs:
        p = Path(item)
        if p.is_dir():
            files += [str(p / f.name) for f in p.iterdir()
                      if f.is_file() and f.suffix.lower() in IMAGE_EXTENSIONS]
        elif p.is_file():
            files.append(item)
        else:
            raise SystemExit(f"opencv_detect: no such file or folder: {item}")
    return sorted(set(files))


def load_grey(path: str) -> tuple[np.ndarray | None, str]:
    """8-bit grey image via cv2, else PIL (if installed); (None, reason) on failure."""
    img = cv2.imread(path, cv2.IMREAD_GRAYSCALE)
    if img is not None:
        return img, ""
    try:
        from PIL import Image
    except ImportError:
        return None, "cv2 cannot read it and PIL is not installed"
    try:
        with Image.open(path) as im:
            return np.ascontiguousarray(np.asarray(im.convert("L"))), ""
    except OSError as exc:
        return None, f"neither cv2 nor PIL can read it ({exc})"


class Detector:
    """One configured OpenCV detector; detect() returns float32 (N,2) corners or None."""

    def __init__(self, board: tuple[int, int], sb: bool, win: int):
        self.pattern = board                       # (cols, rows) = pattern size
        self.sb = sb
        half = max(1, win // 2)
        self.subpix_half = (half, half)
        self.criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.001)
        self.name = "opencv-sb" if sb else "opencv-classic"

    def detect(self, img: np.ndarray) -> np.ndarray | None:
        if self.sb:
            ok, corners = cv2.findChessboardCornersSB(
                img, self.pattern, flags=cv2.CALIB_CB_ACCURACY | cv2.CALIB_CB_EXHAUSTIVE)
        else:
            ok, corners = cv2.findChessboardCorners(
                img, self.pattern,
                flags=cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE)
            if ok:
                corners = cv2.cornerSubPix(img, corners, self.subpix_half, (-1, -1),
                                           self.criteria)
        if not ok or corners is None:
            return None
        return corners.reshape(-1, 2)


def run(files: list[str], det: Detector, repeat: int, verbose: bool) -> list[dict]:
    results = []
    warmed = False
    for path in files:
        img, why = load_grey(path)
        if img is None:
            print(f"opencv_detect: skipping {path}: {why}", file=sys.stderr)
            continue
        if not warmed:
            det.detect(img)   # untimed: OpenCV's one-time initialisation
            warmed = True
        times = []
        corners = None
        for _ in range(repeat):
            t0 = time.perf_counter()
            corners = det.detect(img)
            times.append((time.perf_counter() - t0) * 1e3)
        ms = statistics.median(times)
        found = corners is not None
        results.append({
            "file": path,
            "width": int(img.shape[1]),
            "height": int(img.shape[0]),
            "found": found,
            "corners": [[round(float(u), 4), round(float(v), 4)] for u, v in corners]
                       if found else [],
            "ms": round(ms, 3),
        })
        if verbose:
            print(f"  {path}: {'found' if found else 'not found'} {ms:.1f} ms")
    return results


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="OpenCV checkerboard detection in rigcal's JSON schema.")
    ap.add_argument("inputs", nargs="+", help="image files and/or folders")
    ap.add_argument("--board", required=True, type=parse_board, help="inner corners COLSxROWS, e.g. 9x6")
    ap.add_argument("--sb", action="store_true", help="use findChessboardCornersSB (ACCURACY|EXHAUSTIVE)")
    ap.add_argument("--win", type=int, default=23, help="cornerSubPix window size (full width), default 23 = OpenCV winSize (11,11), the usual call and the one behind the data README reference")
    ap.add_argument("--json", metavar="PATH", help="write detections JSON here")
    ap.add_argument("--truth", metavar="PATH", help="ground_truth.json (or folder) to score against")
    ap.add_argument("--repeat", type=int, default=1, help="timing repeats per image (median reported)")
    ap.add_argument("--threads", type=int, default=1, help="cv2.setNumThreads value, default 1")
    ap.add_argument("-v", "--verbose", action="store_true", help="one line per image")
    args = ap.parse_args(argv)
    if args.repeat < 1:
        ap.error("--repeat must be >= 1")
    if args.win < 3:
        ap.error("--win must be >= 3")

    cv2.setNumThreads(args.threads)
    files = collect_images(args.inputs)
    if not files:
        raise SystemExit("opencv_detect: no images found in " + " ".join(args.inputs))
    det = Detector(args.board, args.sb, args.win)
    images = run(files, det, args.repeat, args.verbose)

    cols, rows = args.board
    doc = {"board": {"cols": cols, "rows": rows}, "images": images}
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(doc, f)
            f.write("\n")

    n_found = sum(im["found"] for im in images)
    med = statistics.median(im["ms"] for im in images) if images else float("nan")
    line = (f"{det.name} {cols}x{rows}: found {n_found}/{len(images)}, "
            f"median {med:.1f} ms/image (threads {args.threads}, repeat {args.repeat})")
    if len(images) != len(files):
        line += f", {len(files) - len(images)} unreadable"
    print(line)
    if args.truth:
        sc = corner_error.score(doc, args.truth)
        print(f"{det.name} vs truth: ", end="")
        corner_error.report(sc)
    return 0


if __name__ == "__main__":
    sys.exit(main())
