"""Verified closures on simulated drives: pose precision and recall of the default pipeline
with the ``gicp`` verifier, and the verification time per candidate.

Each drive runs offline through ``configs/m2dp.yaml`` with ``verifier: gicp`` (its defaults),
which verifies every query's best candidate exactly as the online detector does. A closure is
right by pose when its relative pose lies within 1 m and 2 degrees of the ground truth's; pose
recall is the share of loop frames (4 m, 50 frames back) with a pose-right closure.
``--baseline`` adds the verifier as it was configured before (all points, 0.5, 4 headings);
``--mapclosures`` adds MapClosures 2.2 (KISS-ICP odometry, 100 m local maps, as
``bench_mapclosures.py`` runs it) scored the same way: each local-map closure becomes scan
pairs, and each pair's relative pose is composed from MapClosures' estimate and the KISS-ICP
poses, so it is judged by the same 1 m / 2 degree tolerance. ``--no-seqlpd`` runs only that.

    python benchmarks/bench_verification.py --drive demo:503 --drive kitti00:501 --drive kitti08:502
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import _common
from verifier_criteria import parse_drive

BASELINE = {"criterion": "all", "min_inlier_ratio": 0.5, "headings": 4}


def run_drive(spec: str, verifier_params: dict[str, Any], label: str) -> dict[str, Any]:
    """One offline run with verification; the metrics and the per-candidate times."""
    from seqlpd.assembly import assemble
    from seqlpd.config.loader import load_config
    from seqlpd.pipeline import Pipeline

    _, cfg = load_config("m2dp.yaml")
    cfg["dataset"] = parse_drive(spec)
    cfg["verifier"] = {"type": "gicp", "params": verifier_params}
    cfg["runtime"] = {"progress": False, "plots": False}
    pipe = Pipeline(assemble(cfg))
    t0 = time.perf_counter()
    res = pipe.run()
    verify = pipe.timer.samples.get("verify", [])
    ms = np.asarray(verify, dtype=np.float64)
    pose = res.metrics.get("pose", {})
    return {"drive": spec, "verifier": label, "params": verifier_params,
            "n_frames": len(res.results), "n_loop_queries": res.metrics.get("n_true_loops"),
            "n_candidates_verified": int(ms.size), "closures": len(res.closures),
            "pose_precision": pose.get("pose_precision"),
            "pose_recall": pose.get("pose_recall"),
            "place_precision": pose.get("place_precision"),
            "translation_error_m": pose.get("translation_error_m"),
            "rotation_error_deg": pose.get("rotation_error_deg"),
            "verify_ms": {"median": float(np.median(ms)) if ms.size else None,
                          "p95": float(np.percentile(ms, 95)) if ms.size else None},
            "wall_s": time.perf_counter() - t0}


def run_mapclosures_drive(spec: str) -> dict[str, Any]:
    """MapClosures on one drive, scored as the seqlpd rows are."""
    from bench_mapclosures import run_mapclosures, scan_pair_closures

    from seqlpd.assembly import build_block
    from seqlpd.data.groundtruth import loop_ground_truth
    from seqlpd.eval.poses import pose_metrics

    ds = build_block("dataset", parse_drive(spec))
    t0 = time.perf_counter()
    mc = run_mapclosures(ds, len(ds))
    closures = scan_pair_closures(mc, 4.0)
    poses = np.asarray(ds.poses)
    gt = loop_ground_truth(poses, radius=4.0, min_gap_frames=50)
    q = np.array([c.query for c in closures], np.int64)
    m = np.array([c.match for c in closures], np.int64)
    place_ok = gt.is_match(q, m) if len(q) else np.zeros(0, bool)
    pose = pose_metrics(closures, poses, gt.query_has_loop, place_ok, translation_m=1.0,
                        rotation_deg=2.0)
    return {"drive": spec, "verifier": "MapClosures 2.2 (KISS-ICP odometry)",
            "n_frames": len(ds), "n_loop_queries": gt.n_loop_frames,
            "local_map_closures": len(mc["closures"]), "closures": len(closures),
            "pose_precision": pose.get("pose_precision"), "pose_recall": pose.get("pose_recall"),
            "place_precision": pose.get("place_precision"),
            "translation_error_m": pose.get("translation_error_m"),
            "rotation_error_deg": pose.get("rotation_error_deg"),
            "ms_per_frame": {"median": float(np.median(mc["ms"])),
                             "p95": float(np.percentile(mc["ms"], 95))},
            "wall_s": time.perf_counter() - t0}


def main(argv: list[str] | None = None) -> None:
    """Run each drive (and the baseline settings when asked); write one JSON file."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--drive", action="append", required=True, help="NAME:SEED (repeatable)")
    ap.add_argument("--baseline", action="store_true", help="also the previous settings")
    ap.add_argument("--mapclosures", action="store_true", help="also MapClosures 2.2")
    ap.add_argument("--no-seqlpd", action="store_true", help="skip the seqlpd rows")
    ap.add_argument("--out", type=Path, default=None,
                    help="default: benchmarks/results/verification.json")
    _common.add_setup_only(ap)
    args = ap.parse_args(argv)
    for spec in args.drive:
        parse_drive(spec)  # a wrong spec fails now, not after the drives before it
    out = _common.prepare_output(args.out or _common.RESULTS / "verification.json")
    if args.setup_only:
        return
    rows = []
    for spec in args.drive:
        if args.mapclosures:
            rows.append(run_mapclosures_drive(spec))
            print(json.dumps(rows[-1]), flush=True)
        if args.no_seqlpd:
            continue
        rows.append(run_drive(spec, {}, "gicp (defaults)"))
        print(json.dumps(rows[-1]), flush=True)
        if args.baseline:
            rows.append(run_drive(spec, BASELINE, "gicp, previous settings"))
            print(json.dumps(rows[-1]), flush=True)
    meta = {"machine": f"{platform.node()} {os.cpu_count()} CPUs", "python": sys.version.split()[0],
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}
    out.write_text(json.dumps({"meta": meta, "runs": rows}, indent=2) + "\n")


if __name__ == "__main__":
    main()
