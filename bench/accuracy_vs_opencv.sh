#!/usr/bin/env bash
# Corner accuracy of rigcal's detector vs OpenCV (classic + SB) on synthetic
# renders with known ground truth, all scored by bench/corner_error.py.
#
# Usage (from anywhere; paths are relative to the repo root):
#   bench/accuracy_vs_opencv.sh [--render] [--preset NAME:'SYNTH FLAGS']...
#                               [--skip-rigcal] [--skip-sb] [--no-build] [DIR...]
#
#   DIR           synthetic render folders, each holding ground_truth.json + images
#   --render      first render the standard sets with rigcal synth, seeds 1..3:
#                   sharp-sS:  --blur 0.7 --noise 2
#                   blurry-sS: --blur 1.5 --noise 5
#                 each as: rigcal synth -o DIR --views 20 --size 640x480
#                          --board 10x10 FLAGS --seed S
#                 into OUT/synth/NAME-sS, and score those too
#   --preset N:F  add a render preset (implies --render), e.g. once rigcal has a
#                 fisheye option:  --preset 'fisheye:--blur 0.7 --noise 2 --model FISHEYE'
#   --skip-rigcal only score OpenCV (rendering still needs rigcal)
#   --skip-sb     do not run findChessboardCornersSB
#   --no-build    do not run `cargo build --release -p rigcal-cli` first
#
# Environment: OUT (default /tmp/rigcal-bench), RIGCAL_BIN (default
# target/release/rigcal), REPEAT (opencv_detect.py --repeat, default 1).
# Per set TAG (the folder's name) it writes OUT/accuracy/TAG.TOOL.json
# (detections) and OUT/accuracy/TAG.TOOL.score.json (corner_error.py --json),
# and the table to OUT/accuracy/accuracy_table.md.
# The board passed to the detectors is read from each ground_truth.json.
set -euo pipefail

die() { echo "accuracy_vs_opencv: $*" >&2; exit 1; }

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
OUT=${OUT:-/tmp/rigcal-bench}
RIGCAL=${RIGCAL_BIN:-target/release/rigcal}
REPEAT=${REPEAT:-1}
ACC="$OUT/accuracy"

# name:flags for --render (seeds 1..3 each)
PRESETS=(
  "sharp:--blur 0.7 --noise 2"
  "blurry:--blur 1.5 --noise 5"
)
SEEDS=(1 2 3)
SYNTH_BASE=(--views 20 --size 640x480 --board 10x10)

RENDER=0 SKIP_RIGCAL=0 SKIP_SB=0 BUILD=1
DIRS=()
while [ $# -gt 0 ]; do
  case "$1" in
    --render) RENDER=1 ;;
    --preset)
      [ $# -ge 2 ] || die "--preset needs NAME:'FLAGS'"
      case "$2" in *:*) ;; *) die "--preset wants NAME:'FLAGS', got '$2'" ;; esac
      PRESETS+=("$2"); RENDER=1; shift ;;
    --skip-rigcal) SKIP_RIGCAL=1 ;;
    --skip-sb) SKIP_SB=1 ;;
    --no-build) BUILD=0 ;;
    -h|--help) sed -n '2,29p' "$0"; exit 0 ;;
    -*) die "unknown option $1 (see --help)" ;;
    *) DIRS+=("$1") ;;
  esac
  shift
done
[ "$RENDER" = 1 ] || [ "${#DIRS[@]}" -gt 0 ] || die "give render folders and/or --render (see --help)"

python3 -c 'import cv2, numpy' 2>/dev/null \
  || die "python3 needs OpenCV and numpy: pip install opencv-python-headless numpy"

# Check that `rigcal SUBCOMMAND --help` exists and lists every flag we use.
need_flags() {
  local sub=$1; shift
  local help
  help=$("$RIGCAL" "$sub" --help 2>&1) || die "'$RIGCAL $sub --help' failed: does this rigcal have a $sub command?
$help"
  local f
  for f in "$@"; do
    grep -q -- "$f" <<<"$help" \
      || die "'$RIGCAL $sub' does not list $f in its --help (unknown flag?); this script runs: rigcal $sub ... $*"
  done
}

if [ "$RENDER" = 1 ] || [ "$SKIP_RIGCAL" = 0 ]; then
  if [ "$BUILD" = 1 ]; then
    echo "building rigcal (cargo build --release -p rigcal-cli) ..." >&2
    cargo build --release -p rigcal-cli >&2 || die "cargo build --release -p rigcal-cli failed"
  fi
  [ -x "$RIGCAL" ] || die "rigcal binary not found at $RIGCAL (build it or set RIGCAL_BIN)"
  [ "$SKIP_RIGCAL" = 1 ] || need_flags detect --board --threads --json
fi
mkdir -p "$ACC"

if [ "$RENDER" = 1 ]; then
  # Every flag any preset uses must be known to rigcal synth.
  flags=(-o --views --size --board --seed)
  for p in "${PRESETS[@]}"; do
    for w in ${p#*:}; do
      case "$w" in --*) printf '%s\n' "${flags[@]}" | grep -qx -- "$w" || flags+=("$w") ;; esac
    done
  done
  need_flags synth "${flags[@]}"
  for p in "${PRESETS[@]}"; do
    name=${p%%:*}; read -r -a pflags <<<"${p#*:}"
    for s in "${SEEDS[@]}"; do
      d="$OUT/synth/$name-s$s"
      rm -rf "$d"
      echo "== render $name seed $s -> $d" >&2
      log="$ACC/render-$name-s$s.log"
      "$RIGCAL" synth -o "$d" "${SYNTH_BASE[@]}" "${pflags[@]}" --seed "$s" >"$log" 2>&1 \
        || { tail -n 20 "$log" >&2; die "rigcal synth failed for $name seed $s (log: $log)"; }
      [ -f "$d/ground_truth.json" ] || die "rigcal synth wrote no $d/ground_truth.json"
      DIRS+=("$d")
    done
  done
fi

TAGS=()
for d in "${DIRS[@]}"; do
  gt="$d/ground_truth.json"
  [ -f "$gt" ] || die "$d has no ground_truth.json"
  board=$(python3 bench/bench_helpers.py gt-board "$gt") || die "cannot read the board from $gt"
  tag=$(basename "$d")
  while printf '%s\n' "${TAGS[@]:-}" | grep -qx "$tag"; do tag="$tag+"; done
  TAGS+=("$tag")
  echo "== $tag ($board): $d" >&2
  rm -f "$ACC/$tag".*.json

  if [ "$SKIP_RIGCAL" = 0 ]; then
    log="$ACC/$tag.rigcal.log"
    if ! "$RIGCAL" detect "$d" --board "$board" --threads 1 --json "$ACC/$tag.rigcal.json" >"$log" 2>&1; then
      python3 -c 'import json,sys; json.load(open(sys.argv[1]))["images"]' "$ACC/$tag.rigcal.json" 2>/dev/null \
        || { tail -n 20 "$log" >&2; die "rigcal detect failed on $d (log: $log)"; }
      echo "   rigcal exited non-zero but wrote its JSON (see $log)" >&2
    fi
  fi
  python3 bench/opencv_detect.py "$d" --board "$board" --threads 1 --repeat "$REPEAT" \
    --json "$ACC/$tag.opencv-classic.json" >/dev/null
  if [ "$SKIP_SB" = 0 ]; then
    python3 bench/opencv_detect.py "$d" --board "$board" --sb --threads 1 --repeat "$REPEAT" \
      --json "$ACC/$tag.opencv-sb.json" >/dev/null
  fi
  for tool in rigcal opencv-classic opencv-sb; do
    [ -f "$ACC/$tag.$tool.json" ] || continue
    python3 bench/corner_error.py "$ACC/$tag.$tool.json" "$gt" --json >"$ACC/$tag.$tool.score.json"
    python3 bench/corner_error.py "$ACC/$tag.$tool.json" "$gt" | sed "s/^/   $tool: /" >&2
  done
done

echo
python3 bench/bench_helpers.py accuracy-table "$ACC" "${TAGS[@]}" | tee "$ACC/accuracy_table.md"
echo
echo "(errors in px over corners of images scored one-to-one; mismatched images excluded; files in $ACC)"
