#!/usr/bin/env python3
"""Issue 11, item 1: refits of an air calibration from 5 in-water views, judged on the other 32.

Usage:
    python3 bench/underwater_refit_table.py [--data DIR] [--out DIR] [--rigcal PATH] [--dome-radius R]
        [--dome-thickness T] [--json FILE]

On `underwater-dome-8x6` (37 air and 37 water views, 8x6, 30 mm): detects every image once
(`rigcal detect --precise`, the corners `rigcal calibrate` uses), calibrates in air on all 37 air views and in
water on all 37 water views, then for each first view 0, 5, ..., 30 refits the air calibration from the 5
consecutive water views (`rigcal refit-water`, each variant of VARIANTS) and validates it (`rigcal validate`) on
the other 32.
The ratio is that held-out RMS over the full water calibration's held-out RMS on the same 32 views (which it saw).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path


# (column, refit-water flags)
VARIANTS = [
    ("none", ["--housing", "none"]),
    ("dome_cz", ["--housing", "dome", "--free", "dome_cz"]),
    ("dome", ["--housing", "dome"]),
    ("dome_prior", ["--housing", "dome", "--prior-air"]),
]


def run(cmd: list[str]) -> None:
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"failed: {' '.join(cmd)}\n{p.stdout}\n{p.stderr}")


def subset(det: dict, keep: list[int]) -> dict:
    return {**det, "images": [det["images"][i] for i in keep]}


def main() -> None:
    ap = argparse.ArgumentParser()
    data = Path(os.environ.get("RIGCAL_DATA", Path(__file__).resolve().parents[2] / "shared" / "data"))
    ap.add_argument("--data", default=str(data / "underwater-dome-8x6"))
    ap.add_argument("--out", default="/tmp/underwater_refit")
    ap.add_argument("--rigcal", default="target/release/rigcal")
    ap.add_argument("--dome-radius", default="0.05")
    ap.add_argument("--dome-thickness", default="0.005")
    ap.add_argument("--json")
    a = ap.parse_args()
    out, rc, d = Path(a.out), a.rigcal, Path(a.data)
    if not d.is_dir():
        print(f"skipped: {d} is absent")
        return
    out.mkdir(parents=True, exist_ok=True)
    board = ["--board", "8x6", "--square", "0.03"]
    for name, folder in [("air", "air"), ("water", "underwater")]:
        run([rc, "detect", "--precise", "--board", "8x6", str(d / folder), "--json", str(out / f"{name}.json"), "--quiet"])
        run([rc, "calibrate", "--detections", str(out / f"{name}.json"), *board, "-o", str(out / f"{name}.yaml"), "--quiet"])
    water = json.loads((out / "water.json").read_text())
    n = len(water["images"])
    rows = []
    for first in range(0, n - 5 + 1, 5):
        fit, held = list(range(first, first + 5)), [i for i in range(n) if not first <= i < first + 5]
        (out / f"fit{first}.json").write_text(json.dumps(subset(water, fit)))
        (out / f"held{first}.json").write_text(json.dumps(subset(water, held)))
        row = {"first": first}

        def validate(cal: Path) -> float:
            rep = out / f"{cal.stem}.validate.json"
            run([rc, "validate", str(cal), "--detections", str(out / f"held{first}.json"), *board, "--report", str(rep),
                 "--quiet"])
            return json.loads(rep.read_text())["rms_px"]

        full = validate(out / "water.yaml")
        row["full_water_px"] = full
        for label, flags in VARIANTS:
            cal = out / f"refit_{label}_{first}.yaml"
            extra = ["--dome-radius", a.dome_radius, "--dome-thickness", a.dome_thickness] if "dome" in flags else []
            run([rc, "refit-water", "--air", str(out / "air.yaml"), "--detections", str(out / f"fit{first}.json"), *board,
                 *flags, *extra, "-o", str(cal), "--report", str(out / f"refit_{label}_{first}.json")])
            row[label] = validate(cal) / full
        rows.append(row)
        print(json.dumps(row))
    for label, _ in VARIANTS:
        r = sorted(row[label] for row in rows)
        print(f"{label}: within 10 % on {sum(v <= 1.10 for v in r)} of {len(r)} sets, median {r[len(r) // 2]:.3f}, "
              f"worst {r[-1]:.3f}")
    if a.json:
        Path(a.json).write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
