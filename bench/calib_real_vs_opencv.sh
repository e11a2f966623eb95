#!/usr/bin/env bash
# Real-data calibration, rigcal vs OpenCV on the same files (issue 3, item 1).
#
# Usage: bench/calib_real_vs_opencv.sh [--no-build] [--skip-sb] [SET...]
#
# Per set (pinhole-radtan5, default flags), four rows:
#   rigcal             rigcal calibrate on the images (rigcal's detector)
#   opencv             bench/opencv_detect.py (classic, cornerSubPix winSize (11,11): --win 23) + cv2.calibrateCamera
#   rigcal@opencv      rigcal's solver on OpenCV's corners (rigcal calibrate --detections): checks the solver
#   rigcal@opencv-out  the same with outlier corners set aside (--drop-outlier-corners)
# and for kuka also the SB detector (findChessboardCornersSB, ~35 s) with OpenCV's and rigcal's solvers.
# Data: ${RIGCAL_DATA:-../shared/data}; output in ${OUT:-/tmp/rigcal-bench/real}.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
DATA=${RIGCAL_DATA:-../shared/data}
OUT=${OUT:-/tmp/rigcal-bench/real}
RIGCAL=${RIGCAL_BIN:-target/release/rigcal}
BUILD=1 SB=1
ONLY=()
for a in "$@"; do
  case "$a" in
    --no-build) BUILD=0 ;;
    --skip-sb) SB=0 ;;
    -h|--help) sed -n '2,13p' "$0"; exit 0 ;;
    *) ONLY+=("$a") ;;
  esac
done
[ "$BUILD" = 0 ] || CARGO_BUILD_JOBS=1 cargo build --release -p rigcal-cli >&2
mkdir -p "$OUT/inputs"
SETS=(
  "stereo-left|9x6|0.03|opencv-stereo-9x6/images/left*.jpg"
  "stereo-right|9x6|0.03|opencv-stereo-9x6/images/right*.jpg"
  "kuka|24x17|0.015|kuka-handeye/kuka_2"
  "underwater-air|8x6|0.03|underwater-dome-8x6/air"
  "underwater-water|8x6|0.03|underwater-dome-8x6/underwater"
)
row() {  # name tool json-or-yaml-summary
  printf '| %s | %s | %s |\n' "$1" "$2" "$3"
}
summ_rigcal() { python3 bench/calib_vs_opencv.py summary "$1"; }
summ_cv() { python3 bench/calib_vs_opencv.py summary "$1"; }
echo "| set | tool | views | RMS px | fx | fy | cx | cy |"
echo "|---|---|---|---|---|---|---|---|"
for entry in "${SETS[@]}"; do
  IFS='|' read -r name board square spec <<<"$entry"
  if [ "${#ONLY[@]}" -gt 0 ] && ! printf '%s\n' "${ONLY[@]}" | grep -qx "$name"; then continue; fi
  case "$spec" in
    *'*'*) input="$OUT/inputs/$name"; rm -rf "$input"; mkdir -p "$input"
           for f in $DATA/$spec; do ln -s "$(cd "$(dirname "$f")" && pwd)/$(basename "$f")" "$input/"; done ;;
    *) input="$DATA/$spec" ;;
  esac
  [ -e "$input" ] || { echo "$name: no data at $DATA/$spec, skipped" >&2; continue; }
  "$RIGCAL" calibrate "$input" --board "$board" --square "$square" -o "$OUT/$name.rigcal.yaml" \
    --report "$OUT/$name.rigcal.json" --threads 1 --quiet >/dev/null
  row "$name" rigcal "$(summ_rigcal "$OUT/$name.rigcal.json")"
  python3 bench/opencv_detect.py "$input" --board "$board" --json "$OUT/$name.cvdet.json" >/dev/null
  python3 bench/calib_vs_opencv.py detections "$OUT/$name.cvdet.json" --square "$square" --json "$OUT/$name.opencv.json" >/dev/null
  row "$name" opencv "$(summ_cv "$OUT/$name.opencv.json")"
  "$RIGCAL" calibrate --detections "$OUT/$name.cvdet.json" --board "$board" --square "$square" \
    -o "$OUT/$name.at-cv.yaml" --report "$OUT/$name.at-cv.json" --threads 1 --quiet >/dev/null
  row "$name" rigcal@opencv "$(summ_rigcal "$OUT/$name.at-cv.json")"
  "$RIGCAL" calibrate --detections "$OUT/$name.cvdet.json" --board "$board" --square "$square" --drop-outlier-corners \
    -o "$OUT/$name.at-cv-out.yaml" --report "$OUT/$name.at-cv-out.json" --threads 1 --quiet >/dev/null
  row "$name" rigcal@opencv-out "$(summ_rigcal "$OUT/$name.at-cv-out.json")"
  if [ "$name" = kuka ] && [ "$SB" = 1 ]; then
    python3 bench/opencv_detect.py "$input" --board "$board" --sb --json "$OUT/$name.cvsb.json" >/dev/null
    python3 bench/calib_vs_opencv.py detections "$OUT/$name.cvsb.json" --square "$square" --json "$OUT/$name.opencv-sb.json" >/dev/null
    row "$name" opencv-sb "$(summ_cv "$OUT/$name.opencv-sb.json")"
    "$RIGCAL" calibrate --detections "$OUT/$name.cvsb.json" --board "$board" --square "$square" \
      -o "$OUT/$name.at-sb.yaml" --report "$OUT/$name.at-sb.json" --threads 1 --quiet >/dev/null
    row "$name" rigcal@opencv-sb "$(summ_rigcal "$OUT/$name.at-sb.json")"
  fi
done
