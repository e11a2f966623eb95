#!/usr/bin/env python3
"""cam_from_rig errors, rigcal's joint rig solve against OpenCV stereoCalibrate run pairwise (camera 0 with each
other camera, on the frames both saw), on the same noisy corners (issue 4, item 2).

Usage: python3 bench/rig_vs_opencv.py CORNERS.json...   (written by `cargo run --release --example rig_vs_opencv`)

OpenCV: calibrateCamera per camera on all its views (5 coefficients, default flags), then stereoCalibrate with
CALIB_USE_INTRINSIC_GUESS (intrinsics refined, as rigcal does) on the common frames. Prints a markdown table of
rotation errors (mrad) and translation errors (mm) per camera and set, then a summary: for each rig size and camera,
the RMS error over the sets (seeds) of both tools, rigcal's predicted RMS from its reported standard deviations,
and how many single sets rigcal wins.
"""

import json
import sys

import cv2
import numpy as np


def rot_err(a, b):
    c = (np.trace(a.T @ b) - 1.0) / 2.0
    return float(np.arccos(np.clip(c, -1.0, 1.0)))


def main():
    summary = {}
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
            std = cams[i].get("rigcal_cam_from_rig_std", [0.0] * 6)
            errs = (rot_err(rr, rt), rot_err(r_cv, rt), float(np.linalg.norm(tr - tt)), float(np.linalg.norm(t_cv - tt)),
                    float(np.sum(np.square(std[:3]))), float(np.sum(np.square(std[3:]))))
            summary.setdefault((len(cams), cams[i]["name"]), []).append(errs)
            print(f"| {path.split('/')[-1]} | {cams[i]['name']} | {len(common)} | {1e3 * rot_err(rr, rt):.3f} | "
                  f"{1e3 * rot_err(r_cv, rt):.3f} | {1e3 * np.linalg.norm(tr - tt):.3f} | "
                  f"{1e3 * np.linalg.norm(t_cv - tt):.3f} |")

    print()
    print("| cameras | camera | sets | rigcal rot RMS mrad | OpenCV rot RMS mrad | rigcal predicted rot mrad | "
          "rigcal t RMS mm | OpenCV t RMS mm | rigcal predicted t mm | rigcal better rot / t |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    wins = [0, 0, 0]
    for (n, name), rows in sorted(summary.items()):
        a = np.array(rows)
        rms = np.sqrt(np.mean(np.square(a[:, :4]), axis=0))
        pred = np.sqrt(np.mean(a[:, 4:], axis=0))
        wr, wt = int(np.sum(a[:, 0] < a[:, 1])), int(np.sum(a[:, 2] < a[:, 3]))
        wins = [wins[0] + wr, wins[1] + wt, wins[2] + len(rows)]
        print(f"| {n} | {name} | {len(rows)} | {1e3 * rms[0]:.3f} | {1e3 * rms[1]:.3f} | {1e3 * pred[0]:.3f} | "
              f"{1e3 * rms[2]:.3f} | {1e3 * rms[3]:.3f} | {1e3 * pred[1]:.3f} | {wr}/{len(rows)} / {wt}/{len(rows)} |")
    print(f"\nrigcal better on {wins[0]} of {wins[2]} rotations and {wins[1]} of {wins[2]} translations")


if __name__ == "__main__":
    main()
