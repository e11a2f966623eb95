#!/usr/bin/env bash
# Folder to calibration file, rigcal against OpenCV's Python pipeline, on every real set (issue 15, item 2).
#
# Usage: bench/end_to_end_vs_opencv.sh [--no-build] [--rounds R] [SET...]      (default 3 rounds, all sets)
#
# Per set and round, alternating, both on 2 threads and the same files:
#   rigcal   rigcal calibrate FILES --board B --square S --threads 2 -o OUT/S.yaml --report OUT/S.json
#            (decode, the precise detector, the solve, the files written): the process's wall time;
#   OpenCV   bench/opencv_pipeline.py (imread, findChessboardCorners, cornerSubPix winSize (5,5) on a pool of
#            2 threads, then calibrateCamera with cv2.setNumThreads(2)): the time from the first imread to the end
#            of calibrateCamera (the interpreter's start and imports excluded, which favours OpenCV), and the
#            process's wall time.
# The fisheye sets use a fisheye model on both sides (rigcal --model kannala-brandt, cv2.fisheye.calibrate).
# Wall time and peak memory (the process's maximum resident set) by bench/timed.py. Each tool's best round is kept.
# Prints a markdown table: wall seconds, their ratio, RMS of both, peak MB.
# Data: ${RIGCAL_DATA:-../shared/data}; output in ${OUT:-/tmp/rigcal-bench/e2e}; RIGCAL_BIN (default
# target/release/rigcal).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
DATA=${RIGCAL_DATA:-../shared/data}
OUT=${OUT:-/tmp/rigcal-bench/e2e}
RIGCAL=${RIGCAL_BIN:-target/release/rigcal}
BUILD=1 ROUNDS=3
ONLY=()
while [ $# -gt 0 ]; do
  case "$1" in
    --no-build) BUILD=0 ;;
    --rounds) ROUNDS=$2; shift ;;
    -h|--help) sed -n '2,17p' "$0"; exit 0 ;;
    *) ONLY+=("$1") ;;
  esac
  shift
done
[ "$BUILD" = 0 ] || CARGO_BUILD_JOBS=1 cargo build --release -p rigcal-cli >&2
mkdir -p "$OUT"
# name | board | square (m) | folder | file prefix | fisheye
SETS=(
  "stereo-left|9x6|0.03|opencv-stereo-9x6/images|left|"
  "stereo-right|9x6|0.03|opencv-stereo-9x6/images|right|"
  "kuka_2|24x17|0.015|kuka-handeye/kuka_2|im_|"
  "ros-fisheye|8x6|0.039|ros-fisheye-8x6/mono||fisheye"
  "fish_1|8x6|0.0325|ocamcalib-fisheye/fish_1|Fisheye|fisheye"
  "underwater-air|8x6|0.03|underwater-dome-8x6/air||"
  "underwater-water|8x6|0.03|underwater-dome-8x6/underwater||"
)
echo "| set | images | rigcal s | OpenCV s (pipeline / process) | rigcal / OpenCV pipeline | rigcal RMS px | OpenCV RMS px | rigcal peak MB | OpenCV peak MB |"
echo "|---|---|---|---|---|---|---|---|---|"
for entry in "${SETS[@]}"; do
  IFS='|' read -r name board square rel prefix fisheye <<<"$entry"
  rmodel=() omodel=()
  if [ -n "$fisheye" ]; then rmodel=(--model kannala-brandt); omodel=(--fisheye); fi
  if [ "${#ONLY[@]}" -gt 0 ] && ! printf '%s\n' "${ONLY[@]}" | grep -qx "$name"; then continue; fi
  dir="$DATA/$rel"
  if [ ! -d "$dir" ]; then echo "$name: $dir not found, skipped" >&2; continue; fi
  mapfile -t files < <(find "$dir" -maxdepth 1 -type f -name "${prefix}*" \
    \( -iname '*.png' -o -iname '*.jpg' -o -iname '*.jpeg' -o -iname '*.bmp' -o -iname '*.tif*' \) | sort)
  best_r=999 best_o=999 best_op=999 mem_r=0 mem_o=0 rms_r="" rms_o=""
  for ((round = 1; round <= ROUNDS; round++)); do
    python3 bench/timed.py "$OUT/$name.rtime" "$RIGCAL" calibrate "${files[@]}" --board "$board" "${rmodel[@]}" \
      --square "$square" --threads 2 -o "$OUT/$name.yaml" --report "$OUT/$name.json" >/dev/null 2>"$OUT/$name.rlog" \
      || { tail -5 "$OUT/$name.rlog" >&2; echo "$name: rigcal calibrate failed" >&2; continue 2; }
    read -r t m <"$OUT/$name.rtime"
    best_r=$(python3 -c "print(min($best_r, $t))"); mem_r=$m
    python3 bench/timed.py "$OUT/$name.otime" python3 bench/opencv_pipeline.py "$dir" --board "$board" \
      --square "$square" --threads 2 --prefix "$prefix" "${omodel[@]}" >"$OUT/$name.opencv.json"
    read -r t m <"$OUT/$name.otime"
    best_op=$(python3 -c "print(min($best_op, $t))"); mem_o=$m
    best_o=$(python3 -c "import json; print('%.3f' % min($best_o, json.load(open('$OUT/$name.opencv.json'))['seconds']))")
    echo "$name round $round: rigcal $best_r s, OpenCV $best_o s (process $best_op s)" >&2
  done
  rms_r=$(python3 -c "import json; print('%.4f' % json.load(open('$OUT/$name.json'))['rms_px'])")
  rms_o=$(python3 -c "import json; print('%.4f' % json.load(open('$OUT/$name.opencv.json'))['rms_px'])")
  ratio=$(python3 -c "print('%.2f' % ($best_r / $best_o))")
  echo "| $name | ${#files[@]} | $best_r | $best_o / $best_op | $ratio | $rms_r | $rms_o | $((mem_r / 1024)) | $((mem_o / 1024)) |"
done
