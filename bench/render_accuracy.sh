#!/usr/bin/env bash
# Render-based calibration accuracy, rigcal vs OpenCV (issue 3, item 3).
#
# Usage: bench/render_accuracy.sh [--no-build] [SEED...]        (default seeds 1 2 3 4 5)
#
# For each seed: rigcal synth -o OUT/S --views 20 --board 10x10 --blur 0.7 --noise 2 --seed S (the default
# pinhole-radtan5 camera), then
#   rigcal:  rigcal calibrate OUT/S --board 10x10 --square 0.03 (its own detector), report with std devs;
#   OpenCV:  bench/opencv_detect.py --win CV_WIN (findChessboardCorners + cornerSubPix; default CV_WIN=11, i.e.
#            winSize (5,5): the script's default 23 (winSize (11,11)) is wider than the squares of these renders
#            and pulls corners onto their neighbours in a third of the views), then calibrateCamera
#            (bench/calib_vs_opencv.py detections), 5 coefficients, default flags;
# and bench/projection_error.py scores both against the true camera: the mean over the image of
# |project_est(unproject_true(px)) - px|, as is and after the best small rotation. Also prints, for rigcal,
# the parameter errors divided by the reported standard deviations (z scores).
# Environment: OUT (default /tmp/rigcal-bench/render), RIGCAL_BIN (default target/release/rigcal), CV_WIN.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
OUT=${OUT:-/tmp/rigcal-bench/render}
RIGCAL=${RIGCAL_BIN:-target/release/rigcal}
CV_WIN=${CV_WIN:-11}
BUILD=1
SEEDS=()
for a in "$@"; do
  case "$a" in
    --no-build) BUILD=0 ;;
    -h|--help) sed -n '2,19p' "$0"; exit 0 ;;
    *) SEEDS+=("$a") ;;
  esac
done
[ "${#SEEDS[@]}" -gt 0 ] || SEEDS=(1 2 3 4 5)
[ "$BUILD" = 0 ] || CARGO_BUILD_JOBS=1 cargo build --release -p rigcal-cli >&2
mkdir -p "$OUT"
for s in "${SEEDS[@]}"; do
  d="$OUT/s$s"
  rm -rf "$d"
  "$RIGCAL" synth -o "$d" --views 20 --board 10x10 --blur 0.7 --noise 2 --seed "$s" --quiet >/dev/null
  "$RIGCAL" calibrate "$d" --board 10x10 --square 0.03 -o "$OUT/s$s.rigcal.yaml" --report "$OUT/s$s.rigcal.json" \
    --threads 1 --quiet >/dev/null
  python3 bench/opencv_detect.py "$d" --board 10x10 --win "$CV_WIN" --json "$OUT/s$s.cvdet.json" >/dev/null
  python3 bench/corner_error.py "$OUT/s$s.cvdet.json" "$d/ground_truth.json" | head -1 | sed "s/^/seed $s OpenCV corners: /" >&2
  python3 bench/calib_vs_opencv.py detections "$OUT/s$s.cvdet.json" --square 0.03 --json "$OUT/s$s.opencv.json" >/dev/null
  python3 bench/projection_error.py "$d/ground_truth.json" rigcal="$OUT/s$s.rigcal.yaml" opencv="$OUT/s$s.opencv.json" \
    --json >"$OUT/s$s.score.json"
done
python3 - "$OUT" "${SEEDS[@]}" <<'PY'
import json, sys
out, seeds = sys.argv[1], sys.argv[2:]
rows, z = [], []
print("| seed | rigcal as is px | OpenCV as is px | rigcal rotated px | OpenCV rotated px | rigcal RMS | OpenCV RMS |")
print("|---|---|---|---|---|---|---|")
acc = {"r0": [], "o0": [], "r1": [], "o1": []}
for s in seeds:
    sc = {o["name"]: o for o in json.load(open(f"{out}/s{s}.score.json"))}
    rep = json.load(open(f"{out}/s{s}.rigcal.json"))
    cv = json.load(open(f"{out}/s{s}.opencv.json"))
    r, o = sc["rigcal"], sc["opencv"]
    for k, v in (("r0", r["as_is_px"]), ("o0", o["as_is_px"]), ("r1", r["rotated_px"]), ("o1", o["rotated_px"])):
        acc[k].append(v)
    print(f"| {s} | {r['as_is_px']:.4f} | {o['as_is_px']:.4f} | {r['rotated_px']:.5f} | {o['rotated_px']:.5f} "
          f"| {rep['rms_px']:.4f} | {cv['rms_px']:.4f} |")
    std = rep["cameras"][0]["std"]
    for k, e in r["param_errors"].items():
        if std.get(k):
            z.append((s, k, e / std[k]))
m = {k: sum(v) / len(v) for k, v in acc.items()}
print(f"| mean | {m['r0']:.4f} | {m['o0']:.4f} | {m['r1']:.5f} | {m['o1']:.5f} | | |")
print()
print("rigcal parameter error / reported std (z scores):")
for name in ["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"]:
    zs = [v for (_, k, v) in z if k == name]
    if zs:
        rms = (sum(v * v for v in zs) / len(zs)) ** 0.5
        print(f"  {name}: " + " ".join(f"{v:+.2f}" for v in zs) + f"   (RMS {rms:.2f})")
allz = [v for (_, _, v) in z]
print(f"  all: RMS z = {(sum(v*v for v in allz)/len(allz))**0.5:.2f} over {len(allz)} (1 = consistent)")
PY
