#!/usr/bin/env python3
"""OpenCV's hand-eye results on kuka-handeye/kuka_2 (eye-in-hand), for comparison with `rigcal handeye`.

OpenCV's own pipeline: findChessboardCornersSB corners, calibrateCamera (k1 k2 p1 p2 k3, its default), the
per-view poses of that calibration (cam_from_board), calibrateHandEye with each of its five methods
(gripper_from_cam), and calibrateRobotWorldHandEye with SHAH and LI. Prints and writes JSON:
{method: {"R": [[...]], "t": [...]}} (gripper_from_cam, metres).

usage: handeye_kuka_opencv.py DATA_DIR/kuka-handeye/kuka_2 OUT.json
"""
import glob
import json
import os
import sys

import cv2
import numpy as np


def main():
    d, out = sys.argv[1], sys.argv[2]
    files = sorted(glob.glob(os.path.join(d, "im_*.png")), key=lambda f: int(os.path.basename(f)[3:-4]))
    rows = [list(map(float, l.split())) for l in open(os.path.join(d, "RobotPosesVec.txt")) if l.strip()]
    robot = [np.array(r).reshape(4, 4) for r in rows]
    cols, rws, sq = 24, 17, 0.015
    obj = np.zeros((cols * rws, 3), np.float32)
    obj[:, :2] = np.mgrid[0:cols, 0:rws].T.reshape(-1, 2) * sq
    objs, imgs, used = [], [], []
    size = None
    for f in files:
        g = cv2.imread(f, cv2.IMREAD_GRAYSCALE)
        size = g.shape[::-1]
        ok, c = cv2.findChessboardCornersSB(g, (cols, rws), flags=cv2.CALIB_CB_ACCURACY)
        if ok:
            objs.append(obj)
            imgs.append(c)
            used.append(int(os.path.basename(f)[3:-4]) - 1)
    rms, k, dist, rvecs, tvecs = cv2.calibrateCamera(objs, imgs, size, None, None)
    Rg = [robot[i][:3, :3] for i in used]
    tg = [robot[i][:3, 3] for i in used]
    Rc = [cv2.Rodrigues(r)[0] for r in rvecs]
    tc = [t.reshape(3) for t in tvecs]
    res = {"_views": len(used), "_calibration_rms_px": rms, "_K": k.tolist(), "_dist": dist.ravel().tolist()}
    for name in ["TSAI", "PARK", "HORAUD", "ANDREFF", "DANIILIDIS"]:
        R, t = cv2.calibrateHandEye(Rg, tg, Rc, tc, method=getattr(cv2, "CALIB_HAND_EYE_" + name))
        res[name.lower()] = {"R": R.tolist(), "t": t.ravel().tolist()}
    # Robot-world: world = board, base_from_gripper given as R_base2gripper = gripper_from_base.
    Rgb = [r.T for r in Rg]
    tgb = [-(r.T @ t).reshape(3, 1) for r, t in zip(Rg, tg)]
    tc1 = [t.reshape(3, 1) for t in tc]
    for name in ["SHAH", "LI"]:
        Rbw, tbw, Rgc, tgc = cv2.calibrateRobotWorldHandEye(
            Rc, tc1, Rgb, tgb, method=getattr(cv2, "CALIB_ROBOT_WORLD_HAND_EYE_" + name))
        # gripper2cam maps gripper points into the camera: cam_from_gripper; X = its inverse.
        R = Rgc.T
        t = -(Rgc.T @ tgc.reshape(3))
        res[name.lower()] = {"R": R.tolist(), "t": t.ravel().tolist()}
    for m, v in res.items():
        if not m.startswith("_"):
            print(f"{m:11s} t = {np.round(v['t'], 5)}")
    json.dump(res, open(out, "w"), indent=1)


if __name__ == "__main__":
    main()
