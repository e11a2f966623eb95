#!/usr/bin/env python3
"""Small helpers for bench/detect_vs_opencv.sh and bench/accuracy_vs_opencv.sh.

Usage:
    python3 bench/bench_helpers.py noboard DIR
        Write no-board test images (smooth noise, gradient, dark; 640x480 and
        1920x1200, 8-bit grey PNG, fixed seed) into DIR.
    python3 bench/bench_helpers.py gt-board GROUND_TRUTH.json
        Print the board of a rigcal synth ground truth as COLSxROWS inner
        corners (checked against the corner count of a fully visible image).
    python3 bench/bench_helpers.py detect-table OUT SET...
        Markdown table of found counts and median ms from
        OUT/SET.{rigcal,opencv-classic,opencv-sb}.json (missing file -> "-").
    python3 bench/bench_helpers.py accuracy-table OUT TAG...
        Markdown table from OUT/TAG.TOOL.json (detections) and
        OUT/TAG.TOOL.score.json (bench/corner_error.py --json output).
"""

from __future__ import annotations

import json
import statistics
import sys
from pathlib import Path

import numpy as np

TOOLS = [("rigcal", "rigcal"), ("opencv-classic", "OpenCV classic"), ("opencv-sb", "OpenCV SB")]


def make_noboard(folder: str) -> None:
    import cv2

    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(12345)
    for w, h in [(640, 480), (1920, 1200)]:
        # Smooth noise: coarse random field upsampled with cubic interpolation.
        coarse = rng.uniform(0, 255, size=(max(2, h // 40), max(2, w // 40))).astype(np.float32)
        smooth = cv2.resize(coarse, (w, h), interpolation=cv2.INTER_CUBIC)
        smooth += rng.normal(0, 2, size=smooth.shape).astype(np.float32)
        # Diagonal gradient with mild sensor noise.
        yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
        grad = 20 + 215 * (xx / w * 0.7 + yy / h * 0.3) + rng.normal(0, 2, size=(h, w))
        # Dark frame: almost black with read noise.
        dark = 6 + rng.normal(0, 2, size=(h, w))
        for name, img in [("smooth_noise", smooth), ("gradient", grad), ("dark", dark)]:
            path = out / f"{name}_{w}x{h}.png"
            cv2.imwrite(str(path), np.clip(img, 0, 255).astype(np.uint8))


def gt_board(path: str) -> str:
    p = Path(path)
    if p.is_dir():
        p = p / "ground_truth.json"
    gt = json.loads(p.read_text())
    cols, rows = int(gt["board"]["cols"]), int(gt["board"]["rows"])
    n = None
    for view in gt.get("views", []):
        for im in view.get("images", []):
            if im.get("all_corners_visible", True) and im.get("corners"):
                n = len(im["corners"])
                break
        if n is not None:
            break
    if n is None or n == cols * rows:
        return f"{cols}x{rows}"
    if n == (cols - 1) * (rows - 1):
        print(f"bench_helpers: {p}: board {cols}x{rows} counts squares; using "
              f"{cols - 1}x{rows - 1} inner corners", file=sys.stderr)
        return f"{cols - 1}x{rows - 1}"
    raise SystemExit(f"bench_helpers: {p}: board {cols}x{rows} but a fully visible image "
                     f"has {n} corners")


def _load(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None


def _found_and_ms(doc: dict | None) -> tuple[str, str]:
    if doc is None:
        return "-", "-"
    ims = doc.get("images", [])
    found = sum(bool(im.get("found")) for im in ims)
    ms = [float(im["ms"]) for im in ims if im.get("ms") is not None]
    return f"{found}/{len(ims)}", (f"{statistics.median(ms):.1f}" if ms else "-")


def detect_table(out: str, sets: list[str]) -> str:
    head = ["set"] + [f"found {t}" for _, t in TOOLS] + [f"median ms {t}" for _, t in TOOLS]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for s in sets:
        cells = [_found_and_ms(_load(Path(out) / f"{s}.{key}.json")) for key, _ in TOOLS]
        lines.append("| " + " | ".join([s] + [c[0] for c in cells] + [c[1] for c in cells]) + " |")
    return "\n".join(lines)


def _px(x) -> str:
    return "-" if x is None else f"{x:.4f}"


def accuracy_table(out: str, tags: list[str]) -> str:
    head = ["set", "tool", "found", "corners", "median px", "p95 px", "max px",
            "mismatched", "median ms"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for tag in tags:
        for key, name in TOOLS:
            det = _load(Path(out) / f"{tag}.{key}.json")
            sc = _load(Path(out) / f"{tag}.{key}.score.json")
            if det is None or sc is None:
                continue
            _, ms = _found_and_ms(det)
            lines.append("| " + " | ".join([
                tag, name, f"{sc['images_found']}/{sc['images_total']}", str(sc["corners"]),
                _px(sc["median"]), _px(sc["p95"]), _px(sc["max"]),
                str(sc["images_mismatched"]), ms]) + " |")
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    if len(argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    cmd, args = argv[1], argv[2:]
    if cmd == "noboard" and len(args) == 1:
        make_noboard(args[0])
    elif cmd == "gt-board" and len(args) == 1:
        print(gt_board(args[0]))
    elif cmd == "detect-table" and len(args) >= 2:
        print(detect_table(args[0], args[1:]))
    elif cmd == "accuracy-table" and len(args) >= 2:
        print(accuracy_table(args[0], args[1:]))
    else:
        print(__doc__, file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
