"""Per-frame time of the whole online step (describe, search, sequence match, verification)
on the simulated demo drive, fed frame by frame through ``seqlpd.LoopDetector.add``; plus the
precision of the accepted closures and the pose errors of the verified ones against ground truth.

``step`` = features + descriptor + search + sequence match (the add() time less the time spent
in the verifier); ``with verification`` is the whole add().

    python benchmarks/bench_online.py                       # M2DP, then LPD-Light if it builds
    python benchmarks/bench_online.py --descriptors m2dp --frames 300
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import _common

from seqlpd.online import LoopDetector
from seqlpd.plugins.registry import build


def pose_errors(closures: list[Any], poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation (degrees) and translation (m) errors of verified closures' relative poses.

    The verifier's pose maps query points into the match frame, so the truth is
    ``inv(pose[match]) @ pose[query]``; the error is the residual transform between the two.
    """
    rot, trans = [], []
    for c in closures:
        if c.relative_pose is None:
            continue
        gt = np.linalg.inv(poses[c.match]) @ poses[c.query]
        d = np.linalg.inv(gt) @ c.relative_pose
        rot.append(np.degrees(np.arccos(np.clip((np.trace(d[:3, :3]) - 1) / 2, -1, 1))))
        trans.append(float(np.linalg.norm(d[:3, 3])))
    return np.asarray(rot), np.asarray(trans)


def stat(x: np.ndarray, q: float) -> float | None:
    """Percentile ``q`` of ``x``, None when empty."""
    return float(np.percentile(x, q)) if np.size(x) else None


class Clock:
    """Wraps a bound method and records the milliseconds of each call of the current frame."""

    def __init__(self, fn: Any) -> None:
        self.fn, self.frame_ms, self.calls = fn, 0.0, 0

    def __call__(self, *a: Any, **k: Any) -> Any:
        t0 = time.perf_counter()
        try:
            return self.fn(*a, **k)
        finally:
            self.frame_ms += (time.perf_counter() - t0) * 1000
            self.calls += 1

    def take(self) -> float:
        """This frame's time, and reset."""
        ms, self.frame_ms = self.frame_ms, 0.0
        return ms


def online_config(descriptor: str) -> dict[str, Any]:
    """The demo pipeline (configs/m2dp.yaml: its matcher, clusterer and search settings) with
    ``descriptor`` swapped in; M2DP keeps the demo's ``sign_rule: skew``."""
    from seqlpd.config.loader import load_config

    cfg = load_config("m2dp.yaml")[1]
    cfg["name"] = f"online_{descriptor}"
    if descriptor != cfg["descriptor"]["type"]:
        cfg["descriptor"] = {"type": descriptor}
    return cfg


def run(descriptor: str, dataset: Any, frames: int, verifier: str, radius: float
        ) -> dict[str, Any]:
    """Feed ``frames`` frames; return timing, precision/recall and pose errors."""
    from seqlpd.data.groundtruth import loop_ground_truth

    det = LoopDetector.from_config(online_config(descriptor), verifier=verifier,
                                   recluster="background", min_cluster_frames=100,
                                   recluster_every=200)
    describe = Clock(det.descriptor.describe)
    det.descriptor.describe = describe  # type: ignore[method-assign]
    verify = None
    if det.verifier is not None:
        verify = Clock(det.verifier.verify)
        det.verifier.verify = verify  # type: ignore[method-assign]
    ms, d_ms, v_ms = np.empty(frames), np.empty(frames), np.zeros(frames)
    for i in range(frames):
        f = dataset[i]
        t0 = time.perf_counter()
        det.add(f.points, timestamp=f.timestamp, pose=f.pose)
        ms[i] = (time.perf_counter() - t0) * 1000
        d_ms[i] = describe.take()
        if verify is not None:
            v_ms[i] = verify.take()
    det.close()
    step = ms - v_ms  # features + descriptor + search + sequence match
    poses = dataset.poses[:frames]
    gt = loop_ground_truth(poses, radius=radius, min_gap_frames=50)
    cl = det.closures
    correct = np.array([bool(gt.is_match(np.array([c.query]), np.array([c.match]))[0])
                        for c in cl], bool)
    loops = int(gt.query_has_loop.sum())
    hit = len({c.query for c, ok in zip(cl, correct, strict=True) if ok})
    rot, trans = pose_errors([c for c, ok in zip(cl, correct, strict=True) if ok], poses)
    rot_bad, _ = pose_errors([c for c, ok in zip(cl, correct, strict=True) if not ok], poses)
    ran = v_ms > 0
    out = {"descriptor": descriptor, "frames": frames, "verifier": verifier,
           "load_average": os.getloadavg(),
           "step_ms_median": float(np.median(step)), "step_ms_p95": stat(step, 95),
           "describe_ms_median": float(np.median(d_ms)), "describe_ms_p95": stat(d_ms, 95),
           "search_match_ms_median": float(np.median(step - d_ms)),
           "with_verification_ms_median": float(np.median(ms)), "with_verification_ms_p95":
           stat(ms, 95), "verify_ms_median_when_run": stat(v_ms[ran], 50),
           "verify_ms_p95_when_run": stat(v_ms[ran], 95), "frames_verified": int(ran.sum()),
           "closures": len(cl), "correct": int(correct.sum()),
           "precision": float(correct.mean()) if len(cl) else float("nan"),
           "recall": hit / loops if loops else float("nan"), "queries_with_loop": loops,
           "reverse_closures": int(sum(c.reverse for c in cl)),
           "verified_accepted": int(sum(c.relative_pose is not None for c in cl)),
           "verified_rejected": det.stats.candidates_rejected_verification,
           "rot_err_deg_median": stat(rot, 50), "rot_err_deg_p95": stat(rot, 95),
           "rot_err_deg_max": stat(rot, 100), "trans_err_m_median": stat(trans, 50),
           "trans_err_m_p95": stat(trans, 95), "trans_err_m_max": stat(trans, 100),
           "wrong_closures_rot_err_deg_median": stat(rot_bad, 50),
           "stats": vars(det.stats)}
    print(json.dumps(out, indent=1), flush=True)
    return out


def main(argv: list[str] | None = None) -> None:
    """Parse arguments and run each descriptor."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--descriptors", nargs="+", default=["m2dp", "lpd_light"])
    ap.add_argument("--frames", type=int, default=0, help="0 = the whole drive")
    ap.add_argument("--verifier", default="gicp")
    ap.add_argument("--radius", type=float, default=4.0)
    ap.add_argument("--json", type=Path, default=None,
                    help="default: benchmarks/results/online.json")
    _common.add_setup_only(ap)
    args = ap.parse_args(argv)
    args.json = _common.prepare_output(args.json or _common.RESULTS / "online.json")
    if args.setup_only:
        return
    import torch

    from seqlpd.descriptors.learned import shipped_weights

    weights = ("the shipped lpd_light weights (trained on seeds "
               f"{shipped_weights()['lpd_light']['data_seeds']['train']}, which include this "
               f"drive's seed 7)" if "lpd_light" in shipped_weights() else
               "UNTRAINED (random) weights, none being shipped: its time is real, its closures "
               "are not meaningful")
    print(f"machine: {os.cpu_count()} CPUs (shared with other jobs: medians), torch threads "
          f"{torch.get_num_threads()}, load average {os.getloadavg()}. LPD-Light runs with "
          f"{weights}")
    ds = build("dataset", "sim", route="demo", seed=7)
    n = len(ds) if args.frames == 0 else min(args.frames, len(ds))
    rows = []
    for name in args.descriptors:
        try:
            rows.append(run(name, ds, n, args.verifier, args.radius))
        except Exception as exc:  # a descriptor without weights must not hide the others
            print(f"{name}: not run: {type(exc).__name__}: {exc}")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
