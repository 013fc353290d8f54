"""How the pose graph's level prior (``level_sigma``) changes ``seqlpd slam``'s ATE.

Each drive runs once through ``seqlpd slam`` without the prior; its odometry and verified
closures are then optimised again with each ``--sigma`` (0: no prior). The closures do not
depend on the graph (the detector sees odometry poses), so this is the run the same sigma
would give, up to where the periodic optimisations leave the final one to start from.
Prints and writes, per drive and sigma, the ATE with its planar and vertical parts and the
loop edges kept, and the ATE once 10% more closures between random keyframes, with random
poses, are added (the issue's fault test). ``seqlpd slam``'s default (``LEVEL_SIGMA``)
was chosen with

    python benchmarks/level_prior.py --drive kitti05:11:3 --drive kitti08:21:3 \\
        --sigma 0 0.3 0.1 0.05 0.03 0.01
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import _common
from bench_slam import map_settings, parse_drive_args
from verifier_criteria import parse_drive


def slam_once(spec: str, config: str, odometry: dict[str, Any]
              ) -> tuple[np.ndarray, list[tuple[int, int, np.ndarray]], np.ndarray,
                         dict[str, Any]]:
    """One ``seqlpd slam`` run of the drive without the level prior: its odometry poses,
    its loop edges ``(query, match, relative_pose)``, the ground truth and the metrics."""
    from seqlpd.config.loader import load_config
    from seqlpd.data.poses import read_kitti_poses
    from seqlpd.export import read_closures_csv
    from seqlpd.plugins.registry import build
    from seqlpd.slam.run import run_slam

    _, cfg = load_config(config)
    cfg["dataset"] = parse_drive(spec)
    cfg["runtime"] = {"progress": False, "plots": False}
    with tempfile.TemporaryDirectory() as tmp:
        folder, m = run_slam(cfg, None, Path(tmp), level_sigma=None,
                             odometry_threads=odometry.get("threads", 1),
                             **map_settings(odometry))
        poses = read_kitti_poses(folder / "poses_odometry.txt")
        closures = [c for c in read_closures_csv(folder / "closures.csv")
                    if c.relative_pose is not None]
    block = parse_drive(spec)
    truth = np.asarray(build("dataset", block["type"], **block["params"]).poses, np.float64)
    loops = [(c.query, c.match, np.asarray(c.relative_pose)) for c in closures]
    return poses, loops, truth, m


def drive_rows(spec: str, config: str, sigmas: list[float],
               odometry: dict[str, Any]) -> list[dict[str, Any]]:
    """One ``seqlpd slam`` run of the drive, its graph re-optimised with each sigma."""
    from seqlpd.eval.trajectory import ate_by_axis, ate_rmse

    poses, loops, truth, m = slam_once(spec, config, odometry)
    rows = []
    for sigma in sigmas:
        graph = optimised(poses, loops, sigma)
        faulty = optimised(poses, loops + wrong_loops(len(poses), len(loops) // 10),
                           sigma)
        axes = ate_by_axis(graph.poses, truth)
        rows.append({"drive": spec, "level_sigma": sigma, "n_frames": len(poses),
                     "n_closures": len(loops),
                     "n_loop_edges_kept": int((graph.loop_weights > 0.5).sum()),
                     "ate_odometry_m": m["ate_odometry_m"],
                     "ate_m": ate_rmse(graph.poses, truth),
                     "ate_planar_m": axes["planar"], "ate_vertical_m": axes["vertical"],
                     "ate_with_10pct_wrong_m": ate_rmse(faulty.poses, truth),
                     "wrong_kept": int((faulty.loop_weights[len(loops):] > 0.5).sum())})
        r = rows[-1]
        print(f"{spec} sigma {sigma:g}: ATE {r['ate_m']:.2f} m (planar {r['ate_planar_m']:.2f}, "
              f"vertical {r['ate_vertical_m']:.2f}; odometry {r['ate_odometry_m']:.2f}), "
              f"{r['n_loop_edges_kept']} of {r['n_closures']} loop edges kept; with 10% "
              f"wrong closures {r['ate_with_10pct_wrong_m']:.2f} m, {r['wrong_kept']} of "
              f"them kept", flush=True)
    return rows


def optimised(odometry: np.ndarray, loops: list[tuple[int, int, np.ndarray]],
              sigma: float, **params: Any) -> Any:
    """A pose graph of the odometry and loops at ``level_sigma`` (0: none) and the other
    :class:`~seqlpd.slam.pose_graph.PoseGraphParams` in ``params``, optimised."""
    from seqlpd.slam.pose_graph import PoseGraph

    graph = PoseGraph(level_sigma=sigma or None, **params)
    for pose in odometry:
        graph.add_pose(pose)
    for q, match, t in loops:
        graph.add_loop(q, match, t)
    graph.optimize()
    return graph


def wrong_loops(n: int, count: int, seed: int = 1) -> list[tuple[int, int, np.ndarray]]:
    """``count`` closures between random keyframes at least 50 apart, with random poses
    (up to 20 m and any yaw), as the issue's fault test injects them."""
    from seqlpd.slam.drift import planar

    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        match = int(rng.integers(0, n - 100))
        q = int(rng.integers(match + 50, n))
        x, y = rng.uniform(-20, 20, 2)
        out.append((q, match, planar(float(x), float(y), float(rng.uniform(-np.pi, np.pi)))))
    return out


def main(argv: list[str] | None = None) -> None:
    """Every drive at every sigma; print and write one row each."""
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--sigma", type=float, nargs="+", default=[0.0, 0.05],
                    help="level_sigma values, radians (0: no prior)")
    args, drives = parse_drive_args(ap, argv, level_sigma=False)
    if min(args.sigma) < 0:
        ap.error(f"--sigma must be >= 0, got {args.sigma}")
    out = _common.prepare_output(args.json or _common.RESULTS / "level_prior.json")
    if args.setup_only:
        return
    print(_common.machine(), flush=True)
    rows = [r for d in drives for r in drive_rows(d, args.config, args.sigma,
                                                  args.odometry[0])]
    out.write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
