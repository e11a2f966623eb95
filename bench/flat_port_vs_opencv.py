#!/usr/bin/env python3
"""Issue 11, item 2: a camera behind a flat port, OpenCV's best pinhole fit against rigcal's flat-port model.

Usage:
    python3 bench/flat_port_vs_opencv.py [--out DIR] [--rigcal PATH] [--seed N] [--json FILE]

What it does (every step in this one run, the same detected corners for both tools):
  1. Renders with `rigcal synth` the issue's camera: 1280x960, fx = fy = 640, small radtan distortion, behind a
     flat port 8 cm from the optical centre (normal tilted 1 degree), glass 10 mm, indices 1.0 / 1.49 / 1.333;
     a board of 10x10 squares of 30 mm (9x9 inner corners). 20 calibration views at 0.35-0.8 m, 10 held-out
     views at 0.25-1.6 m (a wider range of distances), and 20 views of the same camera in air.
  2. Detects every corner with `rigcal detect --precise --json`.
  3. OpenCV (cv2.calibrateCamera, 5 coefficients) on the 20 calibration views; each held-out view posed with
     the calibration held (solvePnP, then Levenberg-Marquardt refinement): RMS and max over the held-out corners.
  4. rigcal: `rigcal calibrate` in air, then `rigcal refit-water --housing flat --air` on the 20 in-water views
     (intrinsics held, the port's normal and distance estimated), and `rigcal calibrate --housing flat` (joint,
     no air file); each judged by `rigcal validate` on the 10 held-out views. The port is compared with the truth.

RMS is over corners of the residual's length (sqrt(mean(dx^2 + dy^2))), as both tools report it.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np

CAMERA = [640.0, 640.0, 639.5, 479.5, -0.04, 0.012, 0.0004, -0.0003, 0.0]
NORMAL = [math.sin(math.radians(1.0)), 0.0, math.cos(math.radians(1.0))]
PORT = ["--port-distance", "0.08", "--port-thickness", "0.01", "--n-glass", "1.49", "--n-water", "1.333"]
COLS, ROWS, SQUARE = 9, 9, 0.03


def rot(ax: float, ay: float, az: float) -> np.ndarray:
    cx, sx, cy, sy, cz, sz = math.cos(ax), math.sin(ax), math.cos(ay), math.sin(ay), math.cos(az), math.sin(az)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return rz @ ry @ rx


def visible(r: np.ndarray, t: np.ndarray, margin: float = 40.0) -> bool:
    """Whether every corner lands inside the image with a margin, seen through the port as a pinhole magnified by
    n_water (the port's exact projection moves corners by a few pixels, far less than the margin)."""
    pts = object_points() @ r.T + t
    if (pts[:, 2] <= 0.15).any():
        return False
    f = 640.0 * 1.333
    u = f * pts[:, 0] / pts[:, 2] + 639.5
    v = f * pts[:, 1] / pts[:, 2] + 479.5
    return bool((u > margin).all() and (u < 1279 - margin).all() and (v > margin).all() and (v < 959 - margin).all())


def poses(rng: np.random.Generator, n: int, zmin: float, zmax: float) -> list[dict]:
    """Board poses, every corner in view: the board's centre on a random direction in the field, at a distance
    stratified over [zmin, zmax], tilted up to 40 degrees about x and y and turned up to 0.4 rad about z."""
    out = []
    centre = np.array([(COLS - 1) * SQUARE / 2, (ROWS - 1) * SQUARE / 2, 0.0])
    for k in range(n):
        while True:
            z = zmin + (zmax - zmin) * (k + rng.uniform(0, 1)) / n
            x = rng.uniform(-1, 1) * 0.75 * z * 0.6
            y = rng.uniform(-1, 1) * 0.56 * z * 0.6
            r = rot(math.radians(rng.uniform(-40, 40)), math.radians(rng.uniform(-40, 40)), rng.uniform(-0.4, 0.4))
            t = np.array([x, y, z]) - r @ centre
            if visible(r, t):
                break
        out.append({"R": r.tolist(), "t": t.tolist()})
    return out


def run(cmd: list[str]) -> str:
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"failed: {' '.join(cmd)}\n{p.stdout}\n{p.stderr}")
    return p.stdout


def corners(path: Path) -> list[tuple[str, np.ndarray]]:
    d = json.loads(path.read_text())
    return [(im["file"], np.array(im["corners"], dtype=np.float64)) for im in d["images"] if im["found"]]


def object_points() -> np.ndarray:
    return np.array([[(k % COLS) * SQUARE, (k // COLS) * SQUARE, 0.0] for k in range(COLS * ROWS)])


def opencv(calib: list, held: list) -> dict:
    import cv2

    obj = object_points().astype(np.float32)
    objs = [obj] * len(calib)
    imgs = [c.astype(np.float32).reshape(-1, 1, 2) for _, c in calib]
    rms, k, dist, _, _ = cv2.calibrateCamera(objs, imgs, (1280, 960), None, None)
    # calibrateCamera's RMS is sqrt(sum(dx^2 + dy^2) / N): the residual's length, as rigcal's.
    errs = []
    for _, c in held:
        ok, rv, tv = cv2.solvePnP(obj, c.astype(np.float32), k, dist, flags=cv2.SOLVEPNP_ITERATIVE)
        rv, tv = cv2.solvePnPRefineLM(obj, c.astype(np.float32), k, dist, rv, tv)
        proj, _ = cv2.projectPoints(obj, rv, tv, k, dist)
        errs.extend(np.linalg.norm(proj.reshape(-1, 2) - c, axis=1))
    e = np.array(errs)
    return {"calib_rms_px": float(rms), "heldout_rms_px": float(np.sqrt(np.mean(e**2))), "heldout_max_px": float(e.max())}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="/tmp/flat_port_bench")
    ap.add_argument("--rigcal", default="target/release/rigcal")
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--json")
    a = ap.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(a.seed)
    rc = a.rigcal
    params = ",".join(str(v) for v in CAMERA)
    common = ["--size", "1280x960", "--params", params, "--board", f"{COLS}x{ROWS}", "--square", str(SQUARE), "--quiet"]
    sets = {"calib": poses(rng, 20, 0.35, 0.8), "held": poses(rng, 10, 0.25, 1.6)}
    for name, p in sets.items():
        (out / f"{name}_poses.json").write_text(json.dumps(p))
        run([rc, "synth", "-o", str(out / name), "--poses", str(out / f"{name}_poses.json"), "--housing", "flat",
             "--port-normal", ",".join(str(v) for v in NORMAL), "--seed", str(a.seed), *PORT, *common])
    run([rc, "synth", "-o", str(out / "air"), "--views", "20", "--seed", str(a.seed + 1), *common])
    for name in ["calib", "held", "air"]:
        run([rc, "detect", "--precise", "--board", f"{COLS}x{ROWS}", str(out / name), "--json", str(out / f"{name}.json"),
             "--quiet"])
    calib, held = corners(out / "calib.json"), corners(out / "held.json")
    res = {"views": {"calib": len(calib), "held": len(held)}, "opencv": opencv(calib, held)}
    board = ["--board", f"{COLS}x{ROWS}", "--square", str(SQUARE)]
    run([rc, "calibrate", "--detections", str(out / "air.json"), *board, "-o", str(out / "air.yaml"), "--quiet"])
    run([rc, "refit-water", "--air", str(out / "air.yaml"), "--detections", str(out / "calib.json"), *board,
         "--housing", "flat", "--port-distance", "0.05", "--port-thickness", "0.01", "--n-glass", "1.49",
         "--n-water", "1.333", "-o", str(out / "refit.yaml"), "--report", str(out / "refit.json")])
    run([rc, "calibrate", "--housing", "flat", "--detections", str(out / "calib.json"), *board, "--port-distance",
         "0.05", "--port-thickness", "0.01", "--n-glass", "1.49", "--n-water", "1.333", "-o", str(out / "joint.yaml"),
         "--report", str(out / "joint.json"), "--quiet"])
    truth_n = np.array(NORMAL)
    for name in ["refit", "joint"]:
        run([rc, "validate", str(out / f"{name}.yaml"), "--detections", str(out / "held.json"), *board, "--report",
             str(out / f"{name}.validate.json"), "--quiet"])
        v = json.loads((out / f"{name}.validate.json").read_text())
        r = json.loads((out / f"{name}.json").read_text())
        port = r["port"]
        n = np.array(port["normal"])
        res[name] = {
            "calib_rms_px": r["rms_px"],
            "heldout_rms_px": v["rms_px"],
            "heldout_max_px": v["max_px"],
            "port_distance_error_mm": (port["distance"] - 0.08) * 1e3,
            "port_normal_error_deg": math.degrees(math.acos(min(1.0, float(n @ truth_n / np.linalg.norm(n))))),
        }
    text = json.dumps(res, indent=2)
    print(text)
    if a.json:
        Path(a.json).write_text(text + "\n")


if __name__ == "__main__":
    main()
