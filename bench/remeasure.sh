#!/usr/bin/env bash
# Re-measures, in one go, the figures of docs/ that a refactor of the solver and the pipeline must keep, and prints
# each next to the value the docs state (and the noise they state). About 10-15 minutes on 2 cores after the
# release build; steps can be picked by name.
#
# Usage: bench/remeasure.sh [--no-build] [STEP...]
#   steps (default all, in this order):
#     solve     solve time 13/100/500 views against cv2.calibrateCamera (bench/solve_vs_opencv.sh; docs/calibrate.md)
#     real      real-data calibration, RMS and intrinsics (bench/calib_real_vs_opencv.sh; docs/calibrate.md)
#     render    calibration of rendered sets against the true camera, seeds 1-5 (bench/render_accuracy.sh)
#     stereo    `rigcal stereo` on the OpenCV stereo sample: RMS, baseline, epipolar error, time (docs/rig.md,
#               docs/rectify.md)
#     rigsim    cam_from_rig errors on noisy true corners, seeds 1-10, 3 and 4 cameras (examples/rig_vs_opencv.rs
#               + bench/rig_vs_opencv.py; docs/rig.md table 1)
#     rigrender cam_from_rig errors on rendered rigs, seeds 1-10 (bench/rig_render_vs_opencv.sh; docs/rig.md table 2)
#     detect    detection on calib_sets/default against its truth, and ms per image on the real sets, rigcal only
#               (docs/detect.md, docs/benchmarks.md)
#     remap     map build and remap against OpenCV (bench/remap_vs_opencv.py 50; docs/rectify.md)
# Needs python3 with `pip install opencv-python-headless numpy`; the real sets in ${RIGCAL_DATA:-../shared/data}
# (steps that need them say so and skip when absent). Output and logs in ${OUT:-/tmp/rigcal-bench/remeasure}.
# Not covered (see the figures inventory): OpenCV SB detection times, the detector's accuracy tables
# (bench/accuracy_vs_opencv.sh --render), the no-board timings, the figures checked by tests (cargo test).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
OUT=${OUT:-/tmp/rigcal-bench/remeasure}
DATA=${RIGCAL_DATA:-../shared/data}
BIN=${RIGCAL_BIN:-target/release/rigcal}
BUILD=1
STEPS=()
for a in "$@"; do
  case "$a" in
    --no-build) BUILD=0 ;;
    -h|--help) sed -n '2,23p' "$0"; exit 0 ;;
    solve|real|render|stereo|rigsim|rigrender|detect|remap) STEPS+=("$a") ;;
    *) echo "unknown step or flag: $a (see --help)" >&2; exit 2 ;;
  esac
done
[ "${#STEPS[@]}" -gt 0 ] || STEPS=(solve real render stereo rigsim rigrender detect remap)
python3 -c "import cv2, numpy" 2>/dev/null || { echo "needs: pip install opencv-python-headless numpy" >&2; exit 2; }
[ "$BUILD" = 0 ] || CARGO_BUILD_JOBS=${CARGO_BUILD_JOBS:-2} cargo build --release --workspace --bins --examples >&2
[ -x "$BIN" ] || { echo "no binary at $BIN (build with cargo build --release --workspace --bins --examples)" >&2; exit 2; }
rm -rf "$OUT"
mkdir -p "$OUT"
have_data() { [ -d "$DATA/$1" ] || { echo "  (no data at $DATA/$1: skipped)" >&2; return 1; }; }

for step in "${STEPS[@]}"; do
  start=$(date +%s)
  echo "== $step" >&2
  case "$step" in
    solve)
      OUT="$OUT/solve" bench/solve_vs_opencv.sh --no-build --repeat 5 >"$OUT/solve.md" ;;
    real)
      if have_data opencv-stereo-9x6; then
        OUT="$OUT/real" RIGCAL_BIN="$BIN" bench/calib_real_vs_opencv.sh --no-build >"$OUT/real.md"
      fi ;;
    render)
      OUT="$OUT/render" RIGCAL_BIN="$BIN" bench/render_accuracy.sh --no-build >"$OUT/render.md" 2>"$OUT/render.log" ;;
    stereo)
      if have_data opencv-stereo-9x6; then
        "$BIN" stereo "$DATA/opencv-stereo-9x6/images/left*.jpg" "$DATA/opencv-stereo-9x6/images/right*.jpg" \
          --board 9x6 --square 0.03 --match number -o "$OUT/stereo.yaml" --report "$OUT/stereo.json" >"$OUT/stereo.txt"
      fi ;;
    rigsim)
      files=()
      for n in 3 4; do
        for s in $(seq 1 10); do
          target/release/examples/rig_vs_opencv "$OUT/rigsim-c$n-s$s.json" "$n" "$s" 0.1 14 >/dev/null
          files+=("$OUT/rigsim-c$n-s$s.json")
        done
      done
      python3 bench/rig_vs_opencv.py "${files[@]}" >"$OUT/rigsim.md" ;;
    rigrender)
      bench/rig_render_vs_opencv.sh 10 3 4 >"$OUT/rigrender.md" ;;
    detect)
      "$BIN" detect calib_sets/default --board 9x6 --truth calib_sets/default/ground_truth.json --threads 1 --quiet \
        >"$OUT/detect-default.txt" || true
      mkdir -p "$OUT/inputs"
      for entry in "stereo-left|9x6|opencv-stereo-9x6/images/left*.jpg" \
                   "stereo-right|9x6|opencv-stereo-9x6/images/right*.jpg" \
                   "kuka_2|24x17|kuka-handeye/kuka_2" "ros-fisheye|8x6|ros-fisheye-8x6/mono" \
                   "ocamcalib-fish_1|8x6|ocamcalib-fisheye/fish_1" "underwater-air|8x6|underwater-dome-8x6/air" \
                   "underwater-water|8x6|underwater-dome-8x6/underwater"; do
        IFS='|' read -r name board spec <<<"$entry"
        case "$spec" in
          *'*'*) input="$OUT/inputs/$name"; mkdir -p "$input"
                 for f in $DATA/$spec; do [ -e "$f" ] && ln -sf "$(cd "$(dirname "$f")" && pwd)/$(basename "$f")" "$input/"; done ;;
          *) input="$DATA/$spec" ;;
        esac
        [ -n "$(ls -A "$input" 2>/dev/null)" ] || { echo "  (no data for $name: skipped)" >&2; continue; }
        # The median of 3 runs of the whole set (the docs compare one run of rigcal with OpenCV's best of 3).
        for r in 1 2 3; do
          printf '%s ' "$name"
          "$BIN" detect "$input" --board "$board" --threads 1 --quiet || true
        done >>"$OUT/detect-real.txt"
      done ;;
    remap)
      CARGO_BUILD_JOBS=1 python3 bench/remap_vs_opencv.py 50 >"$OUT/remap.md" ;;
  esac
  echo "   $step: $(( $(date +%s) - start )) s" >&2
done

python3 - "$OUT" <<'PY'
"""Each re-measured figure next to the value the docs state (docs as of issue 8; noise as the docs state it)."""
import json, os, re, statistics, sys

out = sys.argv[1]


def table(name):
    """Rows of the markdown tables in OUT/name (lists of cells), or [] when the step did not run."""
    p = os.path.join(out, name)
    if not os.path.exists(p):
        return []
    rows = []
    for line in open(p):
        if line.startswith("|") and not line.startswith("|---"):
            rows.append([c.strip() for c in line.strip().strip("|").split("|")])
    return rows


def show(section, rows, noise):
    print(f"\n## {section}\n({noise})\n")
    print("| figure | measured | docs |")
    print("|---|---|---|")
    for fig, got, want in rows:
        print(f"| {fig} | {got} | {want} |")


# Solve time (docs/calibrate.md).
docs = {"13": ("1.9", "20.9"), "100": ("14.1", "159.1"), "500": ("68.2", "807.4")}
rows = []
for r in table("solve.md")[1:]:
    v = r[0]
    if v in docs:
        rows.append((f"{v} views: rigcal ms / OpenCV ms / speed-up", f"{r[1]} / {r[2]} / {r[3]}",
                     f"{docs[v][0]} / {docs[v][1]} / {float(docs[v][1]) / float(docs[v][0]):.1f}x"))
        rows.append((f"{v} views: RMS rigcal = OpenCV, fx rigcal = OpenCV", f"{r[4]} = {r[5]}, {r[6]} = {r[7]}",
                     "equal to 1e-4"))
if rows:
    show("Solve time (bench/solve_vs_opencv.sh --repeat 5)", rows,
         "times move by 20 % between runs on the shared machine: compare the two columns of one run; "
         "the last runs 9.8-10.8x, 11.3-11.4x, 11.8-12.1x (issue 15 asks >= 10x at every size)")

# Real data (docs/calibrate.md): views | RMS | fx | fy | cx | cy.
docs = {
    ("stereo-left", "rigcal"): "13/13 | 0.1590 | 533.56 | 533.68 | 342.26 | 234.21",
    ("stereo-left", "opencv"): "13 | 0.4087 | 536.07 | 536.02 | 342.37 | 235.54",
    ("stereo-left", "rigcal@opencv"): "13/13 | 0.4087 | 536.07 | 536.02 | 342.37 | 235.54",
    ("stereo-left", "rigcal@opencv-out"): "13/13 | 0.1757 | 533.27 | 533.33 | 342.22 | 233.95",
    ("stereo-right", "rigcal"): "13/13 | 0.1566 | 537.65 | 537.13 | 327.27 | 249.16",
    ("stereo-right", "opencv"): "13 | 0.4586 | 542.35 | 541.62 | 328.32 | 246.95",
    ("stereo-right", "rigcal@opencv-out"): "13/13 | 0.1824 | 538.03 | 537.51 | 327.09 | 248.95",
    ("kuka", "rigcal"): "28/28 | 0.0793 | 1056.29 | 1056.45 | 958.83 | 586.88",
    ("kuka", "opencv"): "28 | 0.1447 | 1056.45 | 1056.59 | 958.74 | 586.79",
    ("kuka", "opencv-sb"): "28 | 0.0741 | 1056.28 | 1056.41 | 958.79 | 586.95",
    ("kuka", "rigcal@opencv-sb"): "28/28 | 0.0741 | 1056.28 | 1056.41 | 958.79 | 586.95",
    ("underwater-air", "rigcal"): "37/37 | 0.2329 | 2417.21 | 2421.72 | 748.04 | 560.90",
    ("underwater-air", "opencv"): "37 | 0.2426 | 2417.88 | 2422.49 | 748.85 | 561.79",
    ("underwater-water", "rigcal"): "37/37 | 0.2181 | 2498.66 | 2508.05 | 778.91 | 536.74",
    ("underwater-water", "opencv"): "37 | 0.2251 | 2498.83 | 2508.16 | 778.23 | 535.16",
}
rows = []
for r in table("real.md")[1:]:
    key = (r[0], r[1])
    got = " | ".join(r[2:8])
    want = docs.get(key)
    mark = "" if want is None or got == want else " **differs**"
    want = want or "(not in the docs)"
    rows.append((f"{r[0]} {r[1]}: views, RMS, fx, fy, cx, cy", got.replace("|", "/") + mark, want.replace("|", "/")))
if rows:
    show("Real data, pinhole-radtan5 (bench/calib_real_vs_opencv.sh)", rows,
         "deterministic: the same code gives the same digits; the tests (tests/calib_real.rs) bound them")

# Renders (docs/calibrate.md): seed | rigcal as is | OpenCV as is | rigcal rotated | OpenCV rotated.
docs = {"1": ("0.0285", "0.1593", "0.0029", "0.0199"), "2": ("0.0210", "0.0723", "0.0033", "0.0542"),
        "3": ("0.0465", "0.0623", "0.0183", "0.0351"), "4": ("0.0160", "0.1160", "0.0094", "0.0393"),
        "5": ("0.0308", "0.0881", "0.0091", "0.0186"), "mean": ("0.0286", "0.0996", "0.0086", "0.0334")}
rows = []
for r in table("render.md")[1:]:
    if r[0] in docs:
        rows.append((f"seed {r[0]}: as is rigcal / OpenCV, after rotation rigcal / OpenCV",
                     " / ".join(r[1:5]), " / ".join(docs[r[0]])))
p = os.path.join(out, "render.md")
if os.path.exists(p):
    m = re.search(r"all: RMS z = ([\d.]+) over (\d+)", open(p).read())
    if m:
        rows.append(("parameter error / reported std, RMS over all", f"{m.group(1)} over {m.group(2)}", "1.01 over 45"))
if rows:
    show("Renders against the true camera (bench/render_accuracy.sh, seeds 1-5)", rows,
         "seeded renders: deterministic for the same code")

# Stereo sample (docs/rig.md, docs/rectify.md).
p = os.path.join(out, "stereo.txt")
if os.path.exists(p):
    t = open(p).read()
    rows = []
    m = re.search(r"from (\d+) frames in ([\d.]+) ms: RMS ([\d.]+) px", t)
    if m:
        rows.append(("frames, joint RMS px", f"{m.group(1)}, {m.group(3)}", "13, 0.1741"))
        rows.append(("calibration time after detection, ms", m.group(2), "10.5 (7-11 over runs)"))
    for name, want in (("left", "0.1761 (alone 0.1590)"), ("right", "0.1720 (alone 0.1566)")):
        m = re.search(rf"{name}: .*?RMS ([\d.]+) px \(alone ([\d.]+)\)", t)
        if m:
            rows.append((f"{name} RMS px", f"{m.group(1)} (alone {m.group(2)})", want))
    m = re.search(r"baseline ([\d.]+) mm, rectified epipolar error median ([\d.]+) px, p95 ([\d.]+) px", t)
    if m:
        rows.append(("baseline mm", m.group(1), "99.800 (Bouguet 99.80)"))
        rows.append(("epipolar error median / p95 px", f"{m.group(2)} / {m.group(3)}", "0.0442 / 0.1975"))
    show("OpenCV stereo sample (rigcal stereo ... --match number)", rows,
         "deterministic except the time; the time moves with the machine's load")

# Rigs (docs/rig.md): summary rows cameras | camera | sets | rig rot | cv rot | pred rot | rig t | cv t | pred t.
docs_sim = {("3", "cam1"): "0.961 1.053 0.738 0.137 0.147 0.141", ("3", "cam2"): "1.066 1.048 0.865 0.212 0.230 0.206",
            ("4", "cam1"): "0.979 1.053 0.725 0.124 0.147 0.136", ("4", "cam2"): "1.076 1.048 0.830 0.213 0.230 0.193",
            ("4", "cam3"): "0.938 1.237 0.943 0.247 0.372 0.258"}
docs_render = {("3", "cam1"): "0.059 0.060 0.054 0.011 0.012 0.010", ("3", "cam2"): "0.079 0.078 0.070 0.020 0.019 0.016",
               ("4", "cam1"): "0.059 0.060 0.053 0.009 0.012 0.010", ("4", "cam2"): "0.074 0.078 0.068 0.017 0.019 0.016",
               ("4", "cam3"): "0.082 0.105 0.083 0.032 0.039 0.024"}
for name, docs, wins, title in (
        ("rigsim.md", docs_sim, "27 of 50 rotations and 31 of 50 translations",
         "cam_from_rig errors, true corners + 0.1 px noise, seeds 1-10 (examples/rig_vs_opencv.rs)"),
        ("rigrender.md", docs_render, "28 of 50 rotations and 32 of 50 translations",
         "cam_from_rig errors, rendered rigs, seeds 1-10 (bench/rig_render_vs_opencv.sh 10 3 4)")):
    rows = []
    for r in table(name):
        if (r[0], r[1]) in docs and len(r) >= 9:
            rows.append((f"{r[0]} cameras, {r[1]}: rot mrad rigcal OpenCV predicted, t mm rigcal OpenCV predicted",
                         " ".join(r[3:9]), docs[(r[0], r[1])]))
    p = os.path.join(out, name)
    if os.path.exists(p):
        m = re.search(r"rigcal better on (\d+) of (\d+) rotations and (\d+) of (\d+) translations", open(p).read())
        if m:
            rows.append(("rigcal better than OpenCV", m.group(0)[len("rigcal better on "):], wins))
    if rows:
        show(title, rows, "seeded: deterministic for the same code (OpenCV's figures for the same OpenCV)")

# Detection (docs/detect.md, docs/benchmarks.md).
rows = []
p = os.path.join(out, "detect-default.txt")
if os.path.exists(p):
    t = open(p).read()
    m = re.search(r"found in (\d+)/(\d+) images .*median ([\d.]+) ms", t)
    if m:
        rows.append(("calib_sets/default: found, median ms per image (1 thread)", f"{m.group(1)}/{m.group(2)}, {m.group(3)}",
                     "12/12, 1.4"))
    m = re.search(r"(\d+) corners: median ([\d.]+) px, mean ([\d.]+), 95th percentile ([\d.]+), max ([\d.]+)", t)
    if m:
        rows.append(("calib_sets/default: corners, median / mean / p95 / max px", " / ".join(m.groups()),
                     "648 / 0.0102 / 0.0108 / 0.0218 / 0.0294"))
docs = {"stereo-left": ("13/13", 1.6), "stereo-right": ("13/13", 1.5), "kuka_2": ("28/28", 8.9),
        "ros-fisheye": ("24/24", 2.1), "ocamcalib-fish_1": ("15/15", 2.3), "underwater-air": ("37/37", 2.8),
        "underwater-water": ("37/37", 2.7)}
p = os.path.join(out, "detect-real.txt")
if os.path.exists(p):
    runs = {}
    for line in open(p):
        m = re.match(r"(\S+) board \S+ found in (\d+/\d+) images .*median ([\d.]+) ms", line)
        if m:
            runs.setdefault(m.group(1), (m.group(2), []))[1].append(float(m.group(3)))
    for name, (found, ms) in runs.items():
        want = docs.get(name, ("?", "?"))
        rows.append((f"{name}: found, ms per image (median of {len(ms)} runs; range)",
                     f"{found}, {statistics.median(ms):.1f} ({min(ms):.1f}-{max(ms):.1f})", f"{want[0]}, {want[1]}"))
if rows:
    show("Detection (rigcal detect --threads 1)", rows,
         "times move by 10-20 % between runs on the shared machine; the corner figures are deterministic")

# Maps and remap (docs/rectify.md), ranges over 11 runs (map after the f64 ray sums: 6 more runs).
docs = {"640x480": ("0.31-0.42", "0.74-1.03", "0.21-0.28", "0.18-0.28", "7.4e-5"),
        "1920x1080": ("2.32-2.60", "3.68-7.02", "1.40-1.69 (3 runs 2.49-2.73)", "1.33-1.48", "2.4e-4")}
rows = []
for r in table("remap.md")[1:]:
    if r[0] in docs:
        d = docs[r[0]]
        rows.append((f"{r[0]}: rigcal map ms / OpenCV map ms", f"{r[1]} / {r[2]}", f"{d[0]} / {d[1]}"))
        rows.append((f"{r[0]}: rigcal remap / remap_into ms", f"{r[3]} / {r[6]}", f"{d[2]} / {d[3]}"))
        rows.append((f"{r[0]}: largest map difference px", r[8], d[4]))
if rows:
    show("Maps and remap (python3 bench/remap_vs_opencv.py 50)", rows,
         "ranges over runs as stated; one run here: compare with OpenCV's column of the same run")
PY
