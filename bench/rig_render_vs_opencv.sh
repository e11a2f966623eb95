#!/usr/bin/env bash
# cam_from_rig errors on rendered rigs with the foundation's image noise (issue 4, item 2): for each seed, render a
# rig (`rigcal synth --cameras N`, blur 0.7 px, noise 2 grey levels), calibrate it with `rigcal rig`, detect the
# same corners with `rigcal detect --precise` (the preset `rigcal rig` uses), and run OpenCV stereoCalibrate
# pairwise on those corners (bench/rig_vs_opencv.py). Prints the per-set table and the summary over seeds.
#
# Usage: bench/rig_render_vs_opencv.sh [SEEDS] [CAMERAS...]   (default: seeds 1-10, rigs of 3 and 4 cameras)
set -euo pipefail
cd "$(dirname "$0")/.."
seeds=${1:-10}
shift || true
counts=("$@")
[ ${#counts[@]} -gt 0 ] || counts=(3 4)
CARGO_BUILD_JOBS=${CARGO_BUILD_JOBS:-1} cargo build --release -q
bin=target/release/rigcal
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
jsons=()
for n in "${counts[@]}"; do
  for seed in $(seq 1 "$seeds"); do
    set_dir="$work/c${n}_s${seed}"
    "$bin" synth -o "$set_dir" --cameras "$n" --views 14 --seed "$seed" --quiet
    cams=()
    for c in $(seq 0 $((n - 1))); do
      cams+=("cam$c=$set_dir/cam$c")
      "$bin" detect "$set_dir/cam$c" --board 9x6 --precise --json "$set_dir/detect_cam$c.json" --quiet
    done
    "$bin" rig "${cams[@]}" --board 9x6 --square 0.03 -o "$set_dir/rig.yaml" --report "$set_dir/report.json" >/dev/null
    python3 bench/rig_render_json.py "$set_dir" "$n" > "$work/c${n}_s${seed}.json"
    jsons+=("$work/c${n}_s${seed}.json")
  done
done
python3 bench/rig_vs_opencv.py "${jsons[@]}"
