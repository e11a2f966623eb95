#!/usr/bin/env bash
# Run rigcal's checkerboard detector and OpenCV's (classic and SB) on the same
# real image sets, single-threaded, and print a markdown table of found counts
# and median ms per image.
#
# Usage (from anywhere; paths are relative to the repo root):
#   bench/detect_vs_opencv.sh [--skip-rigcal] [--skip-sb] [--no-build] [SET...]
#
#   SET           only these sets (names from the table below); default all
#   --skip-rigcal do not build or run rigcal (its columns show "-")
#   --skip-sb     do not run findChessboardCornersSB (slow: ~1 s/image at 1440x1080)
#   --no-build    do not run `cargo build --release -p rigcal-cli` first
#
# Environment:
#   RIGCAL_DATA   data root (default ../shared/data, relative to the repo root)
#   OUT           output folder (default /tmp/rigcal-bench); per set it gets
#                 SET.rigcal.json, SET.opencv-classic.json, SET.opencv-sb.json,
#                 logs, and detect_table.md
#   RIGCAL_BIN    rigcal binary (default target/release/rigcal)
#   REPEAT        opencv_detect.py --repeat (default 1)
#
# rigcal is run as: rigcal detect INPUT --board B --threads 1 --json OUT/SET.rigcal.json
# Sets given as file globs (stereo left/right) are passed to both tools as a
# folder of symlinks under OUT/inputs/, so both see exactly the same files.
# The "noboard" set is generated (smooth noise, gradient, dark; 640x480 and
# 1920x1200) into OUT/inputs/noboard; every detector should report not found.
set -euo pipefail

die() { echo "detect_vs_opencv: $*" >&2; exit 1; }

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
DATA=${RIGCAL_DATA:-../shared/data}
OUT=${OUT:-/tmp/rigcal-bench}
RIGCAL=${RIGCAL_BIN:-target/release/rigcal}
REPEAT=${REPEAT:-1}

SKIP_RIGCAL=0 SKIP_SB=0 BUILD=1
ONLY=()
for a in "$@"; do
  case "$a" in
    --skip-rigcal) SKIP_RIGCAL=1 ;;
    --skip-sb) SKIP_SB=1 ;;
    --no-build) BUILD=0 ;;
    -h|--help) sed -n '2,28p' "$0"; exit 0 ;;
    -*) die "unknown option $a (see --help)" ;;
    *) ONLY+=("$a") ;;
  esac
done

# name | board (inner corners) | input: folder, or glob relative to DATA
SETS=(
  "stereo-left|9x6|opencv-stereo-9x6/images/left*.jpg"
  "stereo-right|9x6|opencv-stereo-9x6/images/right*.jpg"
  "kuka-handeye|24x17|kuka-handeye/kuka_2"
  "ros-fisheye|8x6|ros-fisheye-8x6/mono"
  "ocamcalib-fisheye|8x6|ocamcalib-fisheye/fish_1"
  "underwater-air|8x6|underwater-dome-8x6/air"
  "underwater-water|8x6|underwater-dome-8x6/underwater"
  "noboard|9x6|@noboard"
)

python3 -c 'import cv2, numpy' 2>/dev/null \
  || die "python3 needs OpenCV and numpy: pip install opencv-python-headless numpy"
mkdir -p "$OUT/inputs" "$OUT/logs"

if [ "$SKIP_RIGCAL" = 0 ]; then
  if [ "$BUILD" = 1 ]; then
    echo "building rigcal (cargo build --release -p rigcal-cli) ..." >&2
    cargo build --release -p rigcal-cli >&2 || die "cargo build --release -p rigcal-cli failed"
  fi
  [ -x "$RIGCAL" ] || die "rigcal binary not found at $RIGCAL (build it, set RIGCAL_BIN, or use --skip-rigcal)"
  help=$("$RIGCAL" detect --help 2>&1) || die "'$RIGCAL detect --help' failed: does this rigcal have a detect command?
$help"
  for flag in --board --threads --json; do
    grep -q -- "$flag" <<<"$help" || die "'$RIGCAL detect' does not list $flag in --help; this script needs: detect INPUT --board B --threads 1 --json PATH"
  done
fi

# Resolve a set's input to a folder or file both tools are given.
set_input() {
  local name=$1 spec=$2
  if [ "$spec" = "@noboard" ]; then
    local d="$OUT/inputs/noboard"
    python3 bench/bench_helpers.py noboard "$d"
    echo "$d"; return
  fi
  case "$spec" in
    *'*'*|*'?'*)
      local d="$OUT/inputs/$name"
      rm -rf "$d"; mkdir -p "$d"
      local n=0 f
      for f in $DATA/$spec; do
        [ -e "$f" ] || continue
        ln -s "$(cd "$(dirname "$f")" && pwd)/$(basename "$f")" "$d/"
        n=$((n + 1))
      done
      [ "$n" -gt 0 ] || return 1
      echo "$d" ;;
    *)
      [ -d "$DATA/$spec" ] || return 1
      echo "$DATA/$spec" ;;
  esac
}

DONE=()
for entry in "${SETS[@]}"; do
  IFS='|' read -r name board spec <<<"$entry"
  if [ "${#ONLY[@]}" -gt 0 ] && ! printf '%s\n' "${ONLY[@]}" | grep -qx "$name"; then
    continue
  fi
  if ! input=$(set_input "$name" "$spec"); then
    echo "== $name: data not found at $DATA/$spec, skipped" >&2
    continue
  fi
  echo "== $name ($board): $input" >&2
  rm -f "$OUT/$name".{rigcal,opencv-classic,opencv-sb}.json

  if [ "$SKIP_RIGCAL" = 0 ]; then
    log="$OUT/logs/$name.rigcal.log"
    if ! "$RIGCAL" detect "$input" --board "$board" --threads 1 --json "$OUT/$name.rigcal.json" >"$log" 2>&1; then
      # A non-zero exit is acceptable only if a valid JSON was still written
      # (e.g. rigcal signalling "no board found" on the noboard set).
      if python3 -c 'import json,sys; json.load(open(sys.argv[1]))["images"]' "$OUT/$name.rigcal.json" 2>/dev/null; then
        echo "   rigcal exited non-zero but wrote its JSON (see $log)" >&2
      else
        tail -n 20 "$log" >&2
        die "rigcal detect failed on $name (log: $log)"
      fi
    fi
    tail -n 1 "$log" | sed 's/^/   rigcal: /' >&2
  fi

  python3 bench/opencv_detect.py "$input" --board "$board" --threads 1 --repeat "$REPEAT" \
    --json "$OUT/$name.opencv-classic.json" | sed 's/^/   /' >&2
  if [ "$SKIP_SB" = 0 ]; then
    python3 bench/opencv_detect.py "$input" --board "$board" --sb --threads 1 --repeat "$REPEAT" \
      --json "$OUT/$name.opencv-sb.json" | sed 's/^/   /' >&2
  fi
  DONE+=("$name")
done

[ "${#DONE[@]}" -gt 0 ] || die "no sets run (unknown set name or data missing under $DATA)"
echo
python3 bench/bench_helpers.py detect-table "$OUT" "${DONE[@]}" | tee "$OUT/detect_table.md"
echo
echo "(median ms over all images of a set, found or not; single thread; JSONs in $OUT)"
