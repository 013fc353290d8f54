"""The pose graph on real KITTI trajectories: drifting odometry made from the ground-truth
poses, true closures at every revisit (4 m, 50 frames back; every 10th loop frame, relative
pose from the truth), then the same with 10% more closures between random keyframes with
random poses. ATE (rigidly aligned) of the odometry, the clean graph and the faulty graph,
and the optimisation time.

    python benchmarks/bench_pose_graph.py --sequence 00 --sequence 05 --sequence 08
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import _common  # noqa: E402

POSES = ROOT.parent / "shared" / "data" / "kitti_poses"


def graph_ate(odo: np.ndarray, truth: np.ndarray, loops: np.ndarray, wrong: int,
              seed: int) -> tuple[float, float, int]:
    """ATE after optimisation, seconds, and loop edges kept."""
    from seqlpd.eval.trajectory import ate_rmse
    from seqlpd.slam import PoseGraph
    from seqlpd.slam.drift import planar

    g = PoseGraph()
    for t in odo:
        g.add_pose(t)
    for q, m in loops:
        g.add_loop(int(q), int(m), np.linalg.inv(truth[m]) @ truth[q])
    rng = np.random.default_rng(seed)
    for _ in range(wrong):
        m = int(rng.integers(0, len(odo) - 100))
        q = int(rng.integers(m + 50, len(odo)))
        g.add_loop(q, m, planar(*rng.uniform(-20, 20, 2), rng.uniform(-np.pi, np.pi)))
    t0 = time.perf_counter()
    g.optimize()
    return ate_rmse(g.poses, truth), time.perf_counter() - t0, int((g.loop_weights > .5).sum())


def main(argv: list[str] | None = None) -> None:
    """One row per sequence: odometry, clean and faulty graph ATE."""
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--sequence", action="append", default=None, help="KITTI sequence (00-10)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", type=Path, default=None)
    _common.add_setup_only(ap)
    args = ap.parse_args(argv)
    seqs = args.sequence or ["00", "05", "08"]
    out = _common.prepare_output(args.json or _common.RESULTS / "pose_graph.json")
    if args.setup_only:
        return
    from seqlpd.data.groundtruth import loop_ground_truth
    from seqlpd.data.poses import read_kitti_poses
    from seqlpd.eval.trajectory import ate_rmse
    from seqlpd.slam.drift import drifting_odometry

    print(_common.machine(), flush=True)
    rows: list[dict[str, Any]] = []
    for seq in seqs:
        truth = read_kitti_poses(POSES / f"{seq}.txt")
        odo = drifting_odometry(truth, seed=args.seed)
        pairs = loop_ground_truth(truth, radius=4.0, min_gap_frames=50).pairs
        _, first = np.unique(pairs[:, 0], return_index=True)
        loops = pairs[first][::10]
        clean, t_clean, _ = graph_ate(odo, truth, loops, 0, args.seed)
        faulty, t_faulty, kept = graph_ate(odo, truth, loops, max(1, len(loops) // 10),
                                           args.seed + 1)
        rows.append({"sequence": seq, "frames": len(truth), "loops": len(loops),
                     "ate_odometry_m": ate_rmse(odo, truth), "ate_clean_m": clean,
                     "ate_faulty_m": faulty, "loops_kept_faulty": kept,
                     "optimise_s_clean": t_clean, "optimise_s_faulty": t_faulty})
        r = rows[-1]
        print(f"KITTI {seq}: {r['frames']} frames, {r['loops']} loops; ATE odometry "
              f"{r['ate_odometry_m']:.2f} m, graph {clean:.3f} m, with 10% wrong closures "
              f"{faulty:.3f} m ({kept} of {len(loops) + max(1, len(loops) // 10)} kept); "
              f"optimise {t_clean:.1f} s / {t_faulty:.1f} s", flush=True)
    out.write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
