#!/usr/bin/env bash
# Hand-eye on synthetic sets (issue 10, "must be true" item 2): OpenCV's seven methods, and rigcal's results when
# present, on the same trials.
#
# Usage: bench/handeye_synth.sh [--no-build] [--trials T] [--seed S]          (default 100 trials, seed 2026)
#
# `cargo run --release --example handeye_synth` draws T trials per setup (eye-in-hand, eye-to-hand; 20 views,
# 0.5 deg / 2 mm on the board poses; and a corner variant through a 1280x960 pinhole, 0.5 px) into OUT
# (rigcal::synth::handeye, see docs/benchmarks.md); bench/handeye_vs_opencv.py then runs cv2.calibrateHandEye
# (Tsai, Park, Horaud, Andreff, Daniilidis) and cv2.calibrateRobotWorldHandEye (Shah, Li) on every trial, writes
# each corner trial's solvePnP poses to corners/target_poses.csv; examples/handeye_solve then runs rigcal's
# pipeline with every method on the same files (rigcal_<method>.json in each trial) and the script runs again to
# score them beside OpenCV, print the tables and write OUT/opencv.json.
# Regenerating OUT removes rigcal_*.json files of an earlier run only if --clean is given.
# Environment: OUT (default /tmp/rigcal-bench/handeye-synth).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
OUT=${OUT:-/tmp/rigcal-bench/handeye-synth}
BUILD=1 TRIALS=100 SEED=2026 CLEAN=0
while [ $# -gt 0 ]; do
  case "$1" in
    --no-build) BUILD=0 ;;
    --trials) TRIALS=$2; shift ;;
    --seed) SEED=$2; shift ;;
    --clean) CLEAN=1 ;;
    -h|--help) sed -n '2,15p' "$0"; exit 0 ;;
    *) echo "unknown argument $1" >&2; exit 2 ;;
  esac
  shift
done
[ "$BUILD" = 0 ] || cargo build --release --example handeye_synth --example handeye_solve >&2
BIN=${CARGO_TARGET_DIR:-$ROOT/target}/release/examples/handeye_synth
SOLVE=${CARGO_TARGET_DIR:-$ROOT/target}/release/examples/handeye_solve
[ "$CLEAN" = 0 ] || rm -rf "$OUT"
mkdir -p "$OUT"
"$BIN" --out "$OUT" --trials "$TRIALS" --seed "$SEED"
# OpenCV first (it writes the corner trials' solvePnP poses), then rigcal on the same files, then the table.
python3 bench/handeye_vs_opencv.py "$OUT" > /dev/null
"$SOLVE" "$OUT"
python3 bench/handeye_vs_opencv.py "$OUT"
