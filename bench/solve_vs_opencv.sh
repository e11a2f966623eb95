#!/usr/bin/env bash
# Solve time, rigcal vs OpenCV calibrateCamera, on the same synthetic corners (issue 3, item 4).
#
# Usage: bench/solve_vs_opencv.sh [--no-build] [--repeat R] [--rounds K] [VIEWS...]      (default views 13 100 500)
#
# `cargo run --release --example bench_solve` draws the views (10x10 board, 30 mm squares, the default
# pinhole-radtan5 camera 640x480, poses tilted up to 50 degrees, seed 1, corner noise 0.2 px), times
# rigcal::calib::calibrate on them (closed form, linear distortion start, Levenberg-Marquardt, outlier checks
# and covariance: the whole call) and writes the corners to OUT/corners-N.json; bench/calib_vs_opencv.py then
# times cv2.calibrateCamera (default flags, 5 coefficients) on the same files. Both single-threaded
# (RAYON_NUM_THREADS=1, cv2.setNumThreads(1)), median of R runs. The tools alternate for K rounds (default 3: the
# shared machine's speed drifts by up to 2x within minutes) and each tool's best round is kept, as
# bench/detect_rounds.py does. Prints a markdown table.
# Environment: OUT (default /tmp/rigcal-bench/solve).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
OUT=${OUT:-/tmp/rigcal-bench/solve}
BUILD=1 REPEAT=5 ROUNDS=3
VIEWS=()
while [ $# -gt 0 ]; do
  case "$1" in
    --no-build) BUILD=0 ;;
    --repeat) REPEAT=$2; shift ;;
    --rounds) ROUNDS=$2; shift ;;
    -h|--help) sed -n '2,15p' "$0"; exit 0 ;;
    *) VIEWS+=("$1") ;;
  esac
  shift
done
[ "${#VIEWS[@]}" -gt 0 ] || VIEWS=(13 100 500)
[ "$BUILD" = 0 ] || CARGO_BUILD_JOBS=1 cargo build --release --example bench_solve >&2
mkdir -p "$OUT"
: >"$OUT/rigcal.jsonl"; : >"$OUT/opencv.jsonl"
for _ in $(seq "$ROUNDS"); do
  for n in "${VIEWS[@]}"; do
    RAYON_NUM_THREADS=1 target/release/examples/bench_solve --out "$OUT" --repeat "$REPEAT" "$n" >>"$OUT/rigcal.jsonl"
    python3 bench/calib_vs_opencv.py corners "$OUT/corners-$n.json" --repeat "$REPEAT" >>"$OUT/opencv.jsonl"
  done
done
python3 - "$OUT" <<'PY'
import json, sys
out = sys.argv[1]
def best(path):
    b = {}
    for d in map(json.loads, open(path)):
        if d["views"] not in b or d["ms"] < b[d["views"]]["ms"]:
            b[d["views"]] = d
    return b
r = best(f"{out}/rigcal.jsonl")
o = best(f"{out}/opencv.jsonl")
print("| views | rigcal ms | OpenCV ms | speed-up | rigcal RMS px | OpenCV RMS px | rigcal fx | OpenCV fx |")
print("|---|---|---|---|---|---|---|---|")
for n in sorted(r):
    a, b = r[n], o[n]
    print(f"| {n} | {a['ms']:.1f} | {b['ms']:.1f} | {b['ms']/a['ms']:.1f}x | {a['rms_px']:.5f} | {b['rms_px']:.5f} "
          f"| {a['fx']:.4f} | {b['fx']:.4f} |")
PY
