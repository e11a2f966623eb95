#!/usr/bin/env python3
"""cam_from_rig errors, rigcal's joint rig solve against OpenCV stereoCalibrate run pairwise (camera 0 with each
other camera, on the frames both saw), on the same noisy corners (issue 4, item 2).

Usage: python3 bench/rig_vs_opencv.py CORNERS.json...   (written by `cargo run --release --example rig_vs_opencv`)

OpenCV: calibrateCamera per camera on all its views (5 coefficients, default flags), then stereoCalibrate with
CALIB_USE_INTRINSIC_GUESS (intrinsics refined, as rigcal does) on the common frames. Prints a markdown table of
rotation errors (mrad) and translation errors (mm) per camera.
"""

import json
import sys

import cv2
import numpy as np


def rot_err(a, b):
    c = (np.trace(a.T @ b) - 1.0) / 2.0
    return float(np.arccos(np.clip(c, -1.0, 1.0)))


def main():
    print("| set | camera | common frames | rigcal rot mrad | OpenCV rot mrad | rigcal t mm | OpenCV t mm |")
    print("|---|---|---|---|---|---|---|")
    crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 200, 1e-12)
    for path in sys.argv[1:]:
        d = json.load(open(path))
        b = d["board"]
        obj = np.array([[c * b["square"], r * b["square"], 0.0] for r in range(b["rows"]) for c in range(b["cols"])],
                       np.float32)
        cams = d["cameras"]
        size = (cams[0]["width"], cams[0]["height"])
        mono = []
        for c in cams:
            pts = [np.array(v["corners"], np.float32).reshape(-1, 1, 2) for v in c["views"]]
            _, k, dist, _, _ = cv2.calibrateCamera([obj] * len(pts), pts, size, None, None, criteria=crit)
            mono.append((k, dist, {v["frame"]: np.array(v["corners"], np.float32).reshape(-1, 1, 2) for v in c["views"]}))
        for i in range(1, len(cams)):
            common = sorted(set(mono[0][2]) & set(mono[i][2]))
            p0 = [mono[0][2][f] for f in common]
            p1 = [mono[i][2][f] for f in common]
            ret = cv2.stereoCalibrate([obj] * len(common), p0, p1, mono[0][0].copy(), mono[0][1].copy(),
                                      mono[i][0].copy(), mono[i][1].copy(), size,
                                      flags=cv2.CALIB_USE_INTRINSIC_GUESS, criteria=crit)
            r_cv, t_cv = ret[5], ret[6].ravel()
            truth = cams[i]["truth_cam_from_rig"]
            rig = cams[i]["rigcal_cam_from_rig"]
            rt, tt = np.array(truth["R"]), np.array(truth["t"])
            rr, tr = np.array(rig["R"]), np.array(rig["t"])
            print(f"| {path.split('/')[-1]} | {cams[i]['name']} | {len(common)} | {1e3 * rot_err(rr, rt):.3f} | "
                  f"{1e3 * rot_err(r_cv, rt):.3f} | {1e3 * np.linalg.norm(tr - tt):.3f} | "
                  f"{1e3 * np.linalg.norm(t_cv - tt):.3f} |")


if __name__ == "__main__":
    main()
