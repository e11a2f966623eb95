#!/usr/bin/env python3
"""Assembles a rendered rig set (ground_truth.json, rigcal rig's report.json, rigcal detect's JSON per camera) into
the input of bench/rig_vs_opencv.py. Usage: python3 bench/rig_render_json.py SET_DIR CAMERAS > OUT.json"""
import json
import os
import sys


def main():
    d, n = sys.argv[1], int(sys.argv[2])
    truth = json.load(open(os.path.join(d, "ground_truth.json")))
    report = json.load(open(os.path.join(d, "report.json")))
    b = truth["board"]
    cams = []
    for c in range(n):
        det = json.load(open(os.path.join(d, f"detect_cam{c}.json")))
        views = [{"frame": os.path.splitext(os.path.basename(im["file"]))[0], "corners": im["corners"]}
                 for im in det["images"] if im.get("found")]
        rc = report["cameras"][c]
        std = rc["cam_from_rig_std"]
        cams.append({
            "name": f"cam{c}", "width": truth["cameras"][c]["width"], "height": truth["cameras"][c]["height"],
            "views": views, "truth_cam_from_rig": truth["cameras"][c]["cam_from_rig"],
            "rigcal_cam_from_rig": rc["cam_from_rig"],
            "rigcal_cam_from_rig_std": std["rotation_rad"] + std["translation_m"],
        })
    print(json.dumps({"board": {"cols": b["cols"], "rows": b["rows"], "square": b["square"]}, "cameras": cams}))


if __name__ == "__main__":
    main()
