#!/usr/bin/env python3
"""Score checkerboard detections against synthetic ground truth.

Usage:
    python3 bench/corner_error.py DETECTIONS.json GROUND_TRUTH.json [--json] [-v]

DETECTIONS.json is in the detection schema shared by `rigcal detect --json` and
bench/opencv_detect.py:

    {"board": {"cols": C, "rows": R},
     "images": [{"file": "...", "width": W, "height": H, "found": true,
                 "corners": [[u, v], ...], "ms": T}, ...]}

GROUND_TRUTH.json is the file written by `rigcal synth` (views[].images[] with
"file" relative to the folder holding ground_truth.json, and "corners").
GROUND_TRUTH may also be given as that folder.

Both tools are scored by the same code (the `score` function, which
opencv_detect.py imports), so the numbers are directly comparable:

* A detection is matched to a ground-truth image by its path relative to the
  ground-truth folder; failing that, by the longest matching path suffix
  (which covers plain basenames).
* The detector's corner order may differ from the ground truth (reversed,
  transposed, ...), so every detected corner is paired with the nearest
  ground-truth corner of the same image.  The pairing must be one-to-one, and
  each error must be below half the distance from that ground-truth corner to
  its nearest ground-truth neighbour (so the pairing is unambiguous).  An image
  that fails this (wrong board size, off-by-one grid, corner on the wrong
  square) is reported as "mismatched" and left out of the error statistics.
* Errors are Euclidean distances in pixels.  Printed: images found / total,
  corners scored, median, mean, 95th percentile and max error.

--json prints the same numbers as one JSON object.  Exit status is 0 even when
images are mismatched (they are reported); it is 2 for unusable input files.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

# A detected corner matches ground-truth corner j only if it is closer to j than
# this fraction of the distance from j to j's nearest ground-truth neighbour.
# At 0.5 the nearest ground-truth corner is then necessarily j (unambiguous).
MAX_ERROR_FRACTION_OF_SPACING = 0.5


@dataclass
class TruthImage:
    rel: str                       # path relative to the ground-truth folder, '/'-separated
    camera: str
    view: int
    corners: np.ndarray            # (K, 2) visible ground-truth corners
    all_visible: bool


@dataclass
class ImageResult:
    rel: str
    found: bool
    status: str                    # "ok", "mismatched", "not found", "missing"
    n_corners: int = 0
    errors: np.ndarray | None = None
    detail: str = ""


@dataclass
class Score:
    total: int                     # ground-truth images
    total_all_visible: int         # ground-truth images with the whole board visible
    found: int                     # ground-truth images where the detector reported a board
    found_all_visible: int
    scored: int                    # found images with a one-to-one match
    mismatched: list[ImageResult] = field(default_factory=list)
    missing: list[str] = field(default_factory=list)        # GT images absent from detections
    unmatched_detections: list[str] = field(default_factory=list)  # detections with no GT image
    partial_found: list[str] = field(default_factory=list)  # found although not all corners visible
    errors: np.ndarray = field(default_factory=lambda: np.zeros(0))
    per_image: list[ImageResult] = field(default_factory=list)

    def stats(self) -> dict:
        e = self.errors
        out = {
            "images_total": self.total,
            "images_all_corners_visible": self.total_all_visible,
            "images_found": self.found,
            "images_found_all_corners_visible": self.found_all_visible,
            "images_scored": self.scored,
            "images_mismatched": len(self.mismatched),
            "images_missing_from_detections": len(self.missing),
            "detections_without_truth": len(self.unmatched_detections),
            "corners": int(e.size),
        }
        if e.size:
            out.update(
                median=float(np.median(e)),
                mean=float(np.mean(e)),
                rms=float(np.sqrt(np.mean(e * e))),
                p95=float(np.percentile(e, 95)),
                max=float(np.max(e)),
            )
        else:
            out.update(median=None, mean=None, rms=None, p95=None, max=None)
        out["mismatched"] = [{"file": r.rel, "detail": r.detail} for r in self.mismatched]
        return out


def load_json(path: str | os.PathLike) -> dict:
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except (OSError, json.JSONDecodeError) as exc:
        raise SystemExit(f"corner_error: cannot read {path}: {exc}")


def resolve_truth_path(path: str | os.PathLike) -> Path:
    p = Path(path)
    if p.is_dir():
        p = p / "ground_truth.json"
    return p


def load_truth(path: str | os.PathLike) -> tuple[Path, list[TruthImage]]:
    """Return (ground-truth folder, images) from a `rigcal synth` ground_truth.json."""
    p = resolve_truth_path(path)
    gt = load_json(p)
    if "views" not in gt:
        raise SystemExit(f"corner_error: {p} has no 'views'; is it a rigcal synth ground truth?")
    images = []
    for vi, view in enumerate(gt["views"]):
        for im in view.get("images", []):
            pts = [c for c in (im.get("corners") or []) if c is not None]
            arr = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
            images.append(TruthImage(
                rel=_norm_rel(im["file"]),
                camera=str(im.get("camera", "")),
                view=int(view.get("index", vi)),
                corners=arr,
                all_visible=bool(im.get("all_corners_visible", True)),
            ))
    return Path(os.path.abspath(p.parent)), images


def _norm_rel(s: str) -> str:
    return "/".join(part for part in Path(s).as_posix().split("/") if part not in ("", "."))


def _parts(s: str) -> list[str]:
    return [x for x in Path(s).as_posix().split("/") if x not in ("", ".")]


def _match_file(det_file: str, det_base: Path | None, gt_dir: Path,
                by_rel: dict[str, TruthImage]) -> TruthImage | None:
    """Find the ground-truth image a detection's 'file' refers to."""
    candidates = [Path(det_file)]
    if det_base is not None and not Path(det_file).is_absolute():
        candidates.append(det_base / det_file)
    for c in candidates:
        try:
            rel = _norm_rel(os.path.relpath(os.path.abspath(c), gt_dir))
        except ValueError:
            continue
        if rel in by_rel:
            return by_rel[rel]
    # Longest unique path-suffix match (a bare basename is a suffix of length 1).
    dparts = _parts(det_file)
    best, best_len, tie = None, 0, False
    for rel, ti in by_rel.items():
        gparts = rel.split("/")
        n = 0
        while n < min(len(dparts), len(gparts)) and dparts[-1 - n] == gparts[-1 - n]:
            n += 1
        if n > best_len:
            best, best_len, tie = ti, n, False
        elif n == best_len and n > 0:
            tie = True
    if best is not None and not tie:
        return best
    return None


def neighbour_spacing(corners: np.ndarray) -> np.ndarray:
    """For each ground-truth corner, the distance to its nearest other corner."""
    if len(corners) < 2:
        return np.full(len(corners), np.inf)
    d = np.linalg.norm(corners[:, None, :] - corners[None, :, :], axis=2)
    np.fill_diagonal(d, np.inf)
    return d.min(axis=1)


def match_corners(det: np.ndarray, truth: np.ndarray) -> tuple[np.ndarray | None, str]:
    """Pair each detected corner with its nearest ground-truth corner.

    Returns (errors, "") for a valid one-to-one match (each error below half
    the local corner spacing), else (None, reason).
    """
    if det.shape[0] == 0:
        return None, "found but no corners"
    if det.shape[0] != truth.shape[0]:
        return None, f"{det.shape[0]} corners detected, {truth.shape[0]} in ground truth"
    if not np.all(np.isfinite(det)):
        return None, "non-finite corner coordinates"
    d = np.linalg.norm(det[:, None, :] - truth[None, :, :], axis=2)
    nearest = d.argmin(axis=1)
    err = d[np.arange(len(det)), nearest]
    uniq = np.unique(nearest).size
    if uniq != len(det):
        return None, f"not one-to-one: {len(det) - uniq} ground-truth corners claimed twice"
    limit = MAX_ERROR_FRACTION_OF_SPACING * neighbour_spacing(truth)[nearest]
    bad = err > limit
    if bad.any():
        k = int(np.argmax(err - limit))
        return None, (f"{int(bad.sum())} corner(s) further than half the corner spacing "
                      f"from ground truth (worst {err[k]:.2f} px, limit {limit[k]:.2f} px); wrong grid?")
    return err, ""


def score(detections: dict, truth_path: str | os.PathLike,
          det_base: str | os.PathLike | None = None) -> Score:
    """Score a detections dict (schema above) against a ground_truth.json path.

    det_base: folder that relative 'file' entries in the detections are
    relative to, when not the current directory (e.g. the JSON's folder).
    """
    gt_dir, truth_images = load_truth(truth_path)
    by_rel = {ti.rel: ti for ti in truth_images}
    base = Path(os.path.abspath(det_base)) if det_base is not None else None

    det_for: dict[str, dict] = {}
    unmatched = []
    for im in detections.get("images", []):
        ti = _match_file(str(im.get("file", "")), base, gt_dir, by_rel)
        if ti is None:
            unmatched.append(str(im.get("file", "")))
        else:
            det_for[ti.rel] = im

    sc = Score(total=len(truth_images),
               total_all_visible=sum(t.all_visible for t in truth_images),
               found=0, found_all_visible=0, scored=0,
               unmatched_detections=unmatched)
    all_err = []
    for ti in truth_images:
        im = det_for.get(ti.rel)
        if im is None:
            sc.missing.append(ti.rel)
            sc.per_image.append(ImageResult(ti.rel, False, "missing"))
            continue
        corners = im.get("corners") or []
        if not im.get("found", False):
            sc.per_image.append(ImageResult(ti.rel, False, "not found"))
            continue
        sc.found += 1
        if ti.all_visible:
            sc.found_all_visible += 1
        else:
            sc.partial_found.append(ti.rel)
        det = np.asarray(corners, dtype=np.float64).reshape(-1, 2)
        err, why = match_corners(det, ti.corners)
        if err is None:
            r = ImageResult(ti.rel, True, "mismatched", det.shape[0], None, why)
            sc.mismatched.append(r)
        else:
            r = ImageResult(ti.rel, True, "ok", det.shape[0], err)
            sc.scored += 1
            all_err.append(err)
        sc.per_image.append(r)
    sc.errors = np.concatenate(all_err) if all_err else np.zeros(0)
    return sc


def format_stats(sc: Score) -> str:
    """One-line human summary."""
    s = sc.stats()
    line = f"found {s['images_found']}/{s['images_total']}"
    if s["images_all_corners_visible"] != s["images_total"]:
        line += f" ({s['images_found_all_corners_visible']}/{s['images_all_corners_visible']} fully visible)"
    line += f", corners {s['corners']}"
    if s["corners"]:
        line += (f", error px: median {s['median']:.4f} mean {s['mean']:.4f} "
                 f"p95 {s['p95']:.4f} max {s['max']:.4f}")
    if s["images_mismatched"]:
        line += f", MISMATCHED {s['images_mismatched']}"
    return line


def report(sc: Score, verbose: bool = False, out=sys.stdout) -> None:
    """Print the summary, then any problems (mismatches, unmatched files)."""
    print(format_stats(sc), file=out)
    for r in sc.mismatched:
        print(f"  mismatched: {r.rel}: {r.detail}", file=out)
    if sc.partial_found:
        print(f"  note: board reported on {len(sc.partial_found)} image(s) where not all "
              f"corners are visible: {', '.join(sc.partial_found[:5])}"
              + (" ..." if len(sc.partial_found) > 5 else ""), file=out)
    if sc.missing:
        print(f"  note: {len(sc.missing)} ground-truth image(s) absent from detections: "
              + ", ".join(sc.missing[:5]) + (" ..." if len(sc.missing) > 5 else ""), file=out)
    if sc.unmatched_detections:
        print(f"  note: {len(sc.unmatched_detections)} detection(s) match no ground-truth image: "
              + ", ".join(sc.unmatched_detections[:5])
              + (" ..." if len(sc.unmatched_detections) > 5 else ""), file=out)
    if verbose:
        for r in sc.per_image:
            if r.errors is not None:
                print(f"  {r.rel}: {r.n_corners} corners, median {np.median(r.errors):.4f} "
                      f"max {r.errors.max():.4f}", file=out)
            else:
                print(f"  {r.rel}: {r.status} {r.detail}", file=out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description="Corner error of checkerboard detections against rigcal synth ground truth.")
    ap.add_argument("detections", help="detections JSON (rigcal detect --json or opencv_detect.py --json)")
    ap.add_argument("truth", help="ground_truth.json (or the folder containing it)")
    ap.add_argument("--json", action="store_true", help="print the statistics as JSON")
    ap.add_argument("-v", "--verbose", action="store_true", help="per-image errors")
    args = ap.parse_args(argv)

    det = load_json(args.detections)
    if "images" not in det:
        print(f"corner_error: {args.detections} has no 'images'", file=sys.stderr)
        return 2
    sc = score(det, args.truth)
    if args.json:
        print(json.dumps(sc.stats(), indent=2))
    else:
        report(sc, verbose=args.verbose)
    return 0


if __name__ == "__main__":
    sys.exit(main())
