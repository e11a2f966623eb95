#!/usr/bin/env python3
"""Detection speed as issue 15 measures it: rigcal and OpenCV's classic detector in alternating rounds.

Usage: python3 bench/detect_rounds.py [--rounds 3] [--rigcal target/release/rigcal] [SET...]

Per set and round, one process per tool, single thread, decoding excluded from both:
  rigcal detect DIR --board B --threads 1            (the fast preset) and with --precise;
  OpenCV findChessboardCorners (adaptive threshold + normalisation) then cornerSubPix with winSize (5,5) (a
  11x11 window: bench/opencv_detect.py --win 11) and with winSize (11,11) (--win 23), one repeat per image.
Each tool's time for a round is the median over the set's images of its ms per image; the table gives each
tool's best round (the best median of the rounds) and the ratio rigcal / OpenCV. Sets are read from
$RIGCAL_DATA (default ../shared/data); a missing set is skipped with a notice.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SETS = [
    ("stereo-left", "9x6", "opencv-stereo-9x6/images", "left"),
    ("stereo-right", "9x6", "opencv-stereo-9x6/images", "right"),
    ("kuka_2", "24x17", "kuka-handeye/kuka_2", ""),
    ("ros-fisheye", "8x6", "ros-fisheye-8x6/mono", ""),
    ("fish_1", "8x6", "ocamcalib-fisheye/fish_1", ""),
    ("underwater-air", "8x6", "underwater-dome-8x6/air", ""),
    ("underwater-water", "8x6", "underwater-dome-8x6/underwater", ""),
]
IMAGE_EXT = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".gif"}


def folder(data: Path, rel: str, prefix: str, tmp: Path) -> Path | None:
    src = data / rel
    if not src.is_dir():
        return None
    if not prefix:
        return src
    d = tmp / f"{rel.replace('/', '_')}_{prefix}"
    d.mkdir(parents=True, exist_ok=True)
    for f in sorted(src.iterdir()):
        if f.name.startswith(prefix) and f.suffix.lower() in IMAGE_EXT:
            link = d / f.name
            if not link.exists():
                link.symlink_to(f.resolve())
    return d


def median_ms(path: Path) -> tuple[float, int, int]:
    images = json.loads(path.read_text())["images"]
    return statistics.median(i["ms"] for i in images), sum(1 for i in images if i["found"]), len(images)


def run_rigcal(binary: str, d: Path, board: str, out: Path, precise: bool) -> tuple[float, int, int]:
    cmd = [binary, "detect", str(d), "--board", board, "--threads", "1", "--json", str(out)]
    if precise:
        cmd.append("--precise")
    subprocess.run(cmd, check=False, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return median_ms(out)


def run_opencv(d: Path, board: str, out: Path, win: int) -> tuple[float, int, int]:
    cmd = [sys.executable, str(ROOT / "bench/opencv_detect.py"), str(d), "--board", board, "--threads", "1",
           "--win", str(win), "--json", str(out)]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return median_ms(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--rigcal", default=str(ROOT / "target/release/rigcal"))
    ap.add_argument("sets", nargs="*")
    a = ap.parse_args()
    data = Path(os.environ.get("RIGCAL_DATA", ROOT.parent / "shared/data"))
    tools = ["rigcal fast", "rigcal precise", "OpenCV (5,5)", "OpenCV (11,11)"]
    rows = []
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        for name, board, rel, prefix in SETS:
            if a.sets and name not in a.sets:
                continue
            d = folder(data, rel, prefix, tmp)
            if d is None:
                print(f"{name}: not found under {data}, skipped", file=sys.stderr)
                continue
            best = {k: (float("inf"), 0, 0) for k in tools}
            for r in range(a.rounds):
                runs = [
                    ("rigcal fast", lambda: run_rigcal(a.rigcal, d, board, tmp / "r.json", False)),
                    ("OpenCV (5,5)", lambda: run_opencv(d, board, tmp / "o5.json", 11)),
                    ("rigcal precise", lambda: run_rigcal(a.rigcal, d, board, tmp / "p.json", True)),
                    ("OpenCV (11,11)", lambda: run_opencv(d, board, tmp / "o11.json", 23)),
                ]
                for k, f in runs:
                    res = f()
                    if res[0] < best[k][0]:
                        best[k] = res
                print(f"{name} round {r + 1}: " + ", ".join(f"{k} {best[k][0]:.2f}" for k in tools), file=sys.stderr)
            rows.append((name, best))
    print("| set | found (rigcal / OpenCV) | rigcal fast ms | rigcal precise ms | OpenCV (5,5) ms | OpenCV (11,11) ms "
          "| fast / (5,5) | fast / (11,11) | precise / (5,5) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, b in rows:
        f, p, o5, o11 = (b[k] for k in tools)
        print(f"| {name} | {f[1]}/{f[2]} / {o5[1]}/{o5[2]} | {f[0]:.2f} | {p[0]:.2f} | {o5[0]:.2f} | {o11[0]:.2f} "
              f"| {f[0] / o5[0]:.2f} | {f[0] / o11[0]:.2f} | {p[0] / o5[0]:.2f} |")


if __name__ == "__main__":
    main()
