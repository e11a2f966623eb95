#!/usr/bin/env python3
"""Mean projection error of estimated cameras against a rendered set's true camera (issue 3, item 3).

Usage:
    python3 bench/projection_error.py GROUND_TRUTH.json NAME=CAMERA [NAME=CAMERA ...] [--step 8] [--json]

CAMERA is a rigcal calibration file (.yaml) or a JSON written by `bench/calib_vs_opencv.py detections --json`
(fx fy cx cy dist). Both must be pinhole radial-tangential (k1 k2 p1 p2 k3); the truth is read from the ground
truth's camera 0. Over a grid of pixels (every STEP pixels of the image), each pixel is unprojected with the true
camera and projected with the estimated one:

    as_is     = mean |project_est(unproject_true(px)) - px|
    rotated   = the same after the rotation R (3 parameters, fitted by Gauss-Newton) that minimises the mean
                squared distance of project_est(R unproject_true(px)) to px: a small rotation of the camera
                trades against the principal point, and is absorbed by the board poses in a calibration.

Prints one line per camera (or JSON with --json) plus the parameter errors against the truth.
"""

from __future__ import annotations

import argparse
import json
import sys

import cv2
import numpy as np


def load_camera(path: str):
    if path.endswith((".yaml", ".yml")):
        # The calibration file: only the fields needed here, parsed without a YAML library.
        params, in_params = {}, False
        for line in open(path, encoding="utf-8"):
            s = line.rstrip()
            if s.strip() == "params:":
                in_params = True
                continue
            if in_params:
                if s.startswith("    ") and ":" in s:
                    k, v = s.strip().split(":", 1)
                    params[k] = float(v)
                    continue
                break
        d = [params.get(k, 0.0) for k in ("k1", "k2", "p1", "p2", "k3")]
        return params["fx"], params["fy"], params["cx"], params["cy"], np.array(d)
    with open(path, encoding="utf-8") as f:
        c = json.load(f)
    return c["fx"], c["fy"], c["cx"], c["cy"], np.array(c["dist"][:5])


def kmat(fx, fy, cx, cy):
    return np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1.0]])


def project(cam, rays, w=(0.0, 0.0, 0.0)):
    """Pixels of rays rotated by the axis-angle vector w (given as a vector: a matrix would lose small angles)."""
    fx, fy, cx, cy, d = cam
    rv = np.asarray(w, np.float64).reshape(3, 1)
    px, _ = cv2.projectPoints(rays.reshape(-1, 1, 3), rv, np.zeros(3), kmat(fx, fy, cx, cy), d)
    return px.reshape(-1, 2)


def distort(d, x):
    k1, k2, p1, p2, k3 = d
    r2 = (x ** 2).sum(1)
    rad = 1 + k1 * r2 + k2 * r2 ** 2 + k3 * r2 ** 3
    xx, yy = x[:, 0], x[:, 1]
    return np.stack([xx * rad + 2 * p1 * xx * yy + p2 * (r2 + 2 * xx ** 2),
                     yy * rad + p1 * (r2 + 2 * yy ** 2) + 2 * p2 * xx * yy], 1)


def undistort(cam, px):
    """Normalised undistorted points whose distorted image is px (Newton, numeric 2x2 Jacobian)."""
    fx, fy, cx, cy, d = cam
    target = np.stack([(px[:, 0] - cx) / fx, (px[:, 1] - cy) / fy], 1)
    x = target.copy()
    h = 1e-7
    for _ in range(50):
        f = distort(d, x) - target
        jx = (distort(d, x + [h, 0]) - distort(d, x - [h, 0])) / (2 * h)
        jy = (distort(d, x + [0, h]) - distort(d, x - [0, h])) / (2 * h)
        det = jx[:, 0] * jy[:, 1] - jy[:, 0] * jx[:, 1]
        dx = (jy[:, 1] * f[:, 0] - jy[:, 0] * f[:, 1]) / det
        dy = (-jx[:, 1] * f[:, 0] + jx[:, 0] * f[:, 1]) / det
        x = x - np.stack([dx, dy], 1)
    return x


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("truth")
    ap.add_argument("cameras", nargs="+")
    ap.add_argument("--step", type=int, default=8)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    gt = json.load(open(a.truth, encoding="utf-8"))
    c0 = gt["cameras"][0]
    p = c0["params"]
    truth = (p["fx"], p["fy"], p["cx"], p["cy"], np.array([p.get(k, 0.0) for k in ("k1", "k2", "p1", "p2", "k3")]))
    w, h = c0["width"], c0["height"]
    us, vs = np.meshgrid(np.arange(0, w, a.step, dtype=np.float64), np.arange(0, h, a.step, dtype=np.float64))
    px = np.stack([us.ravel(), vs.ravel()], 1)
    und = undistort(truth, px)
    rays = np.hstack([und, np.ones((len(und), 1))])
    # Keep the pixels whose true undistortion is exact (the round trip returns them).
    back = project(truth, rays)
    ok = np.linalg.norm(back - px, axis=1) < 1e-6
    px, rays = px[ok], rays[ok]
    out = []
    for item in a.cameras:
        name, path = item.split("=", 1)
        cam = load_camera(path)
        e0 = np.linalg.norm(project(cam, rays) - px, axis=1).mean()
        w_rot = np.zeros(3)
        for _ in range(10):
            r0 = (project(cam, rays, w_rot) - px).ravel()
            J = np.zeros((len(r0), 3))
            for k in range(3):
                dw = np.zeros(3)
                dw[k] = 1e-6
                J[:, k] = ((project(cam, rays, w_rot + dw) - px).ravel() - r0) / 1e-6
            w_rot -= np.linalg.lstsq(J, r0, rcond=None)[0]
        e1 = np.linalg.norm(project(cam, rays, w_rot) - px, axis=1).mean()
        errs = {k: cam[i] - truth[i] for i, k in enumerate(("fx", "fy", "cx", "cy"))}
        errs.update({k: float(cam[4][i] - truth[4][i]) for i, k in enumerate(("k1", "k2", "p1", "p2", "k3"))})
        out.append({"name": name, "as_is_px": float(e0), "rotated_px": float(e1),
                    "rotation_deg": float(np.linalg.norm(w_rot) * 180 / np.pi), "param_errors": errs,
                    "pixels": int(len(px))})
    if a.json:
        print(json.dumps(out))
    else:
        for o in out:
            pe = " ".join(f"{k} {v:+.4g}" for k, v in o["param_errors"].items())
            print(f"{o['name']}: as is {o['as_is_px']:.4f} px, after rotation {o['rotated_px']:.4f} px "
                  f"({o['rotation_deg']:.4f} deg); {pe}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
