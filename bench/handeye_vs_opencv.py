#!/usr/bin/env python3
"""OpenCV's seven hand-eye methods on the synthetic trials of examples/handeye_synth.rs, in the same run.

Usage:
    python3 bench/handeye_vs_opencv.py DIR [--json OUT]   (default OUT: DIR/opencv.json)

DIR is what `cargo run --release --example handeye_synth -- --out DIR` wrote: DIR/<setup>/trial_<tt>/ with
robot_poses.txt (row-major 4x4 base_from_gripper per line), target_poses.csv (frame_id,tx,ty,tz,qx,qy,qz,qw:
measured cam_from_board, quaternion Hamilton, scalar last), truth.json (x, z as {R rows, t}); and
DIR/<setup>/trial_<tt>/corners/ with corners.csv, camera.json, board.json, robot_poses.txt, truth.json.

Four variants are scored: each setup with the poses-only sets ("poses": 0.5 deg / 2 mm on the board poses), and
each setup through the corners ("corners": the board poses that OpenCV's own solvePnP (SOLVEPNP_ITERATIVE, the
camera's intrinsics) gets from the noisy corners). Those poses are written to corners/target_poses.csv (same
format as above), so that rigcal's solvers use the SAME poses.

Methods and the direction mapping (X = gripper_from_cam eye-in-hand, base_from_cam eye-to-hand; the robot's
"motion" M_i = base_from_gripper eye-in-hand, gripper_from_base eye-to-hand, so that M_i X C_i = Z in both):
- cv2.calibrateHandEye(R_gripper2base, t_gripper2base, R_target2cam, t_target2cam, method) with TSAI, PARK,
  HORAUD, ANDREFF, DANIILIDIS. "a2b" in OpenCV is the transform taking points of frame a into frame b, i.e.
  b_from_a. Eye-in-hand: gripper2base = base_from_gripper, target2cam = cam_from_board, the result cam2gripper =
  gripper_from_cam = X. Eye-to-hand: pass the inverted robot poses (gripper_from_base) as gripper2base; the result
  is then base_from_cam = X.
- cv2.calibrateRobotWorldHandEye(R_world2cam, t_world2cam, R_base2gripper, t_base2gripper, method) with SHAH and
  LI solves cTw wTb = cTg gTb (world2cam_i base2world = gripper2cam base2gripper_i) for base2world (wTb) and
  gripper2cam (cTg).
  - Eye-in-hand: world = board, so world2cam = cam_from_board, base2gripper = gripper_from_base =
    inv(base_from_gripper); then gripper2cam = cam_from_gripper = inv(X) and base2world = board_from_base = inv(Z).
  - Eye-to-hand: cam_from_board_i board_from_gripper = cam_from_base base_from_gripper_i, so OpenCV's "world" is
    our board, its "base" our gripper and its "gripper" our base: world2cam = cam_from_board, base2gripper =
    base_from_gripper (the robot's poses as written); then gripper2cam = cam_from_base = inv(X) and base2world =
    board_from_gripper = inv(Z).
  In both, base2gripper = inv(M_i) and X = inv(gripper2cam).
The mapping is checked on every run: each method on trial 0's noise-free true board poses (truth.json's
cam_from_board_true) must give X to 1e-6 (reported as "truth_check"; a wrong direction gives errors of metres).

Scores per method: the mean (and median) over trials of the rotation error of X (degrees, the angle of
R_est R_true^T) and of its translation error (mm, |t_est - t_true|); and which OpenCV method is best, separately
for rotation and translation.

--rigcal hook (always on): a file rigcal_<method>.json ({"x": {"R": rows, "t": [..]}}) in a trial's folder (or in
its corners/ folder for the corner variant) is scored the same way and shown beside OpenCV, with its ratio to
OpenCV's best. A method must have a file in every trial of a variant to be scored there.

Python 3, numpy, opencv-python-headless.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import statistics
import sys
from pathlib import Path

import numpy as np

SETUPS = ["eye-in-hand", "eye-to-hand"]
HAND_EYE = ["TSAI", "PARK", "HORAUD", "ANDREFF", "DANIILIDIS"]
ROBOT_WORLD = ["SHAH", "LI"]


def quat_to_rot(qx: float, qy: float, qz: float, qw: float) -> np.ndarray:
    q = np.array([qw, qx, qy, qz], dtype=float)
    n = np.linalg.norm(q)
    if not (math.isfinite(n) and n > 1e-9):
        raise ValueError("zero or non-finite quaternion")
    w, x, y, z = q / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def rot_to_quat(r: np.ndarray) -> tuple[float, float, float, float]:
    """(qx, qy, qz, qw), Hamilton, scalar last, qw >= 0."""
    import cv2

    rvec, _ = cv2.Rodrigues(r)
    angle = float(np.linalg.norm(rvec))
    if angle < 1e-15:
        return 0.0, 0.0, 0.0, 1.0
    axis = rvec.ravel() / angle
    s = math.sin(angle / 2)
    return axis[0] * s, axis[1] * s, axis[2] * s, math.cos(angle / 2)


def make(r: np.ndarray, t: np.ndarray) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = r
    m[:3, 3] = np.asarray(t, dtype=float).ravel()
    return m


def inv(m: np.ndarray) -> np.ndarray:
    r, t = m[:3, :3], m[:3, 3]
    return make(r.T, -r.T @ t)


def rigid(d: dict) -> np.ndarray:
    return make(np.array(d["R"], dtype=float), np.array(d["t"], dtype=float))


def to_rigid(m: np.ndarray) -> dict:
    return {"R": m[:3, :3].tolist(), "t": m[:3, 3].tolist()}


def read_robot_poses(path: Path) -> list[np.ndarray]:
    poses = []
    for n, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        v = [float(x) for x in line.split()]
        if len(v) != 16:
            raise SystemExit(f"{path}:{n}: expected 16 numbers, got {len(v)}")
        poses.append(np.array(v).reshape(4, 4))
    return poses


def read_target_poses(path: Path) -> list[np.ndarray]:
    with path.open() as f:
        rows = list(csv.DictReader(f))
    return [
        make(quat_to_rot(*(float(r[k]) for k in ("qx", "qy", "qz", "qw"))), [float(r[k]) for k in ("tx", "ty", "tz")])
        for r in rows
    ]


def write_target_poses(path: Path, poses: list[np.ndarray]) -> None:
    lines = ["frame_id,tx,ty,tz,qx,qy,qz,qw"]
    for v, m in enumerate(poses):
        q = rot_to_quat(m[:3, :3])
        lines.append(f"view_{v:02}," + ",".join(repr(float(x)) for x in [*m[:3, 3], *q]))
    path.write_text("\n".join(lines) + "\n")


def solve_pnp_poses(folder: Path) -> list[np.ndarray]:
    """cam_from_board of each view from corners.csv by OpenCV's solvePnP (iterative), camera.json's intrinsics."""
    import cv2

    cam = json.loads((folder / "camera.json").read_text())
    board = json.loads((folder / "board.json").read_text())
    p = dict(zip(cam["param_names"], cam["params"]))
    if cam["model"] not in ("pinhole-radtan5", "pinhole-radtan4", "pinhole-k1k2"):
        raise SystemExit(f"{folder / 'camera.json'}: model {cam['model']} has no OpenCV pinhole equivalent here")
    k = np.array([[p["fx"], 0, p["cx"]], [0, p["fy"], p["cy"]], [0, 0, 1]], dtype=float)
    dist = np.array([p.get(n, 0.0) for n in ("k1", "k2", "p1", "p2", "k3")], dtype=float)
    cols, rows, s = board["cols"], board["rows"], board["square"]
    obj = np.array([[(i % cols) * s, (i // cols) * s, 0.0] for i in range(cols * rows)], dtype=float)
    views: dict[str, dict[int, tuple[float, float]]] = {}
    with (folder / "corners.csv").open() as f:
        for r in csv.DictReader(f):
            views.setdefault(r["frame_id"], {})[int(r["corner_id"])] = (float(r["u"]), float(r["v"]))
    poses = []
    for fid in sorted(views):
        ids = sorted(views[fid])
        img = np.array([views[fid][i] for i in ids], dtype=float)
        ok, rvec, tvec = cv2.solvePnP(obj[ids], img, k, dist, flags=cv2.SOLVEPNP_ITERATIVE)
        if not ok:
            raise SystemExit(f"{folder}: solvePnP failed on {fid}")
        r, _ = cv2.Rodrigues(rvec)
        poses.append(make(r, tvec))
    return poses


def opencv_x(method: str, setup: str, base_from_gripper: list[np.ndarray], cam_from_board: list[np.ndarray]):
    """X (gripper_from_cam or base_from_cam) by one OpenCV method; see the module's docstring for the mapping."""
    import cv2

    motion = base_from_gripper if setup == "eye-in-hand" else [inv(g) for g in base_from_gripper]
    r_c = [c[:3, :3] for c in cam_from_board]
    t_c = [c[:3, 3].reshape(3, 1) for c in cam_from_board]
    if method in HAND_EYE:
        r, t = cv2.calibrateHandEye(
            [m[:3, :3] for m in motion],
            [m[:3, 3].reshape(3, 1) for m in motion],
            r_c,
            t_c,
            method=getattr(cv2, f"CALIB_HAND_EYE_{method}"),
        )
        return make(r, t)
    b2g = [inv(m) for m in motion]
    _r_b2w, _t_b2w, r_g2c, t_g2c = cv2.calibrateRobotWorldHandEye(
        r_c,
        t_c,
        [m[:3, :3] for m in b2g],
        [m[:3, 3].reshape(3, 1) for m in b2g],
        method=getattr(cv2, f"CALIB_ROBOT_WORLD_HAND_EYE_{method}"),
    )
    return inv(make(r_g2c, t_g2c))


def errors(est: np.ndarray, truth: np.ndarray) -> tuple[float, float]:
    d = est[:3, :3] @ truth[:3, :3].T
    c = max(-1.0, min(1.0, (np.trace(d) - 1) / 2))
    return math.degrees(math.acos(c)), 1000.0 * float(np.linalg.norm(est[:3, 3] - truth[:3, 3]))


def trials_of(root: Path, setup: str) -> list[Path]:
    return sorted(p for p in (root / setup).glob("trial_*") if p.is_dir())


def summary(per_trial: list[dict]) -> dict:
    rot = [p["rot_deg"] for p in per_trial]
    tr = [p["trans_mm"] for p in per_trial]
    ok = all(math.isfinite(v) for v in rot + tr)
    return {
        "rot_deg_mean": statistics.fmean(rot) if ok else float("nan"),
        "trans_mm_mean": statistics.fmean(tr) if ok else float("nan"),
        "rot_deg_median": statistics.median(rot) if ok else float("nan"),
        "trans_mm_median": statistics.median(tr) if ok else float("nan"),
        "trials": len(per_trial),
        "per_trial": per_trial,
    }


def truth_check(root: Path) -> dict:
    """Every method on trial 0's true board poses: X must come back (the direction mapping is right)."""
    out = {}
    for setup in SETUPS:
        trials = trials_of(root, setup)
        if not trials:
            continue
        truth = json.loads((trials[0] / "truth.json").read_text())
        robot = read_robot_poses(trials[0] / "robot_poses.txt")
        exact = [rigid(c) for c in truth["cam_from_board_true"]]
        x = rigid(truth["x"])
        res = {}
        for m in HAND_EYE + ROBOT_WORLD:
            r, t = errors(opencv_x(m, setup, robot, exact), x)
            res[m] = {"rot_deg": r, "trans_mm": t}
            if not (r < 1e-4 and t < 1e-3):
                print(f"truth check FAILED: {setup} {m} on exact poses: {r:.3g} deg, {t:.3g} mm", file=sys.stderr)
        out[setup] = res
    return out


def score_variant(root: Path, setup: str, corners: bool) -> dict | None:
    trials = trials_of(root, setup)
    if not trials:
        return None
    per_method: dict[str, list[dict]] = {m: [] for m in HAND_EYE + ROBOT_WORLD}
    rigcal: dict[str, list[dict]] = {}
    for trial in trials:
        folder = trial / "corners" if corners else trial
        if corners and not (folder / "corners.csv").exists():
            return None
        truth = json.loads((folder / "truth.json").read_text())
        x_true = rigid(truth["x"])
        robot = read_robot_poses(folder / "robot_poses.txt")
        if corners:
            poses = solve_pnp_poses(folder)
            write_target_poses(folder / "target_poses.csv", poses)
        else:
            poses = read_target_poses(folder / "target_poses.csv")
        if len(poses) != len(robot):
            raise SystemExit(f"{folder}: {len(poses)} board poses but {len(robot)} robot poses")
        for m in per_method:
            try:
                x = opencv_x(m, setup, robot, poses)
                r, t = errors(x, x_true)
                xd = to_rigid(x)
            except Exception as e:  # noqa: BLE001 - an OpenCV failure is a result, recorded as such
                r, t, xd = float("nan"), float("nan"), {"error": str(e)}
            per_method[m].append({"trial": trial.name, "rot_deg": r, "trans_mm": t, "x": xd})
        for f in sorted(folder.glob("rigcal_*.json")):
            name = f.stem[len("rigcal_") :]
            x = rigid(json.loads(f.read_text())["x"])
            r, t = errors(x, x_true)
            rigcal.setdefault(name, []).append({"trial": trial.name, "rot_deg": r, "trans_mm": t})
    methods = {m: summary(v) for m, v in per_method.items()}
    finite = {m: s for m, s in methods.items() if math.isfinite(s["rot_deg_mean"])}
    best_r = min(finite, key=lambda m: finite[m]["rot_deg_mean"])
    best_t = min(finite, key=lambda m: finite[m]["trans_mm_mean"])
    out = {
        "trials": len(trials),
        "methods": methods,
        "best_rotation": {"method": best_r, "rot_deg_mean": finite[best_r]["rot_deg_mean"]},
        "best_translation": {"method": best_t, "trans_mm_mean": finite[best_t]["trans_mm_mean"]},
        "rigcal": {},
    }
    for name, v in rigcal.items():
        if len(v) != len(trials):
            print(f"rigcal_{name}: in {len(v)} of {len(trials)} trials of {setup}, not scored", file=sys.stderr)
            continue
        s = summary(v)
        s["rot_ratio_to_best"] = s["rot_deg_mean"] / out["best_rotation"]["rot_deg_mean"]
        s["trans_ratio_to_best"] = s["trans_mm_mean"] / out["best_translation"]["trans_mm_mean"]
        out["rigcal"][name] = s
    return out


def print_table(title: str, v: dict) -> None:
    print(f"\n{title} ({v['trials']} trials): mean (median) error of X")
    print("| method | rotation (deg) | translation (mm) |")
    print("|---|---|---|")
    for m, s in v["methods"].items():
        mark_r = " **best**" if m == v["best_rotation"]["method"] else ""
        mark_t = " **best**" if m == v["best_translation"]["method"] else ""
        print(
            f"| OpenCV {m} | {s['rot_deg_mean']:.3f} ({s['rot_deg_median']:.3f}){mark_r} "
            f"| {s['trans_mm_mean']:.2f} ({s['trans_mm_median']:.2f}){mark_t} |"
        )
    for m, s in v["rigcal"].items():
        print(
            f"| rigcal {m} | {s['rot_deg_mean']:.3f} ({s['rot_deg_median']:.3f}), {s['rot_ratio_to_best']:.2f}x best "
            f"| {s['trans_mm_mean']:.2f} ({s['trans_mm_median']:.2f}), {s['trans_ratio_to_best']:.2f}x best |"
        )


def certificates(root: Path) -> dict:
    """How many of rigcal's certified solves ran and were tight, per setup and method file."""
    out: dict = {}
    for setup in SETUPS:
        for f in sorted(root.glob(f"{setup}/trial_*/rigcal_*.json")):
            c = json.loads(f.read_text()).get("certificate")
            if not isinstance(c, dict):
                continue
            e = out.setdefault(f"{f.stem[len('rigcal_'):]} {setup}", {"files": 0, "computed": 0, "tight": 0})
            e["files"] += 1
            e["computed"] += int(bool(c.get("computed")))
            e["tight"] += int(c.get("tight") is True)
    return out


def main() -> int:
    import cv2

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", type=Path)
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--rigcal", action="store_true", help="accepted for clarity: rigcal_*.json files are always scored")
    a = ap.parse_args()
    root = a.dir
    manifest = root / "manifest.json"
    result = {
        "opencv_version": cv2.__version__,
        "settings": json.loads(manifest.read_text()) if manifest.exists() else None,
        "truth_check": truth_check(root),
        "variants": {},
    }
    bad = [
        f"{s} {m}"
        for s, r in result["truth_check"].items()
        for m, e in r.items()
        if not (e["rot_deg"] < 1e-4 and e["trans_mm"] < 1e-3)
    ]
    for setup in SETUPS:
        for corners in (False, True):
            key = f"{setup} {'corners' if corners else 'poses'}"
            v = score_variant(root, setup, corners)
            if v is None:
                continue
            result["variants"][key] = v
            print_table(key, v)
    result["certificates"] = certificates(root)
    for key, c in result["certificates"].items():
        print(f"certificates of rigcal_{key}: {c['computed']} computed, {c['tight']} tight of {c['files']} trials")
    out = a.json or root / "opencv.json"
    out.write_text(json.dumps(result, indent=1) + "\n")
    print(f"\nwrote {out}")
    if bad:
        print(f"direction check failed for: {', '.join(bad)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
