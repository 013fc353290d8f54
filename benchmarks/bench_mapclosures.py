"""SeqLPD's online detector side by side with MapClosures (+ KISS-ICP odometry), on the same
simulated drives and the same scan-level ground truth, in one run.

MapClosures runs as its own pipeline does (``map_closures/pipeline.py`` of PyPI
``map-closures``): KISS-ICP registers every scan; the deskewed scans are integrated into a
voxel local map; when the vehicle has moved ``max_range`` (100 m) from the local map's origin,
the map is closed, MapClosures is queried with it (``get_closures``, which never matches maps
fewer than 4 ids apart), and closures with more than ``inliers_threshold`` RANSAC inliers are
kept. The sim has no per-point timestamps, so deskewing is off.

Local-map closures become scan pairs as the MapClosures authors describe for comparisons with
scan-based methods: every scan of the query local map is placed in the reference local map
with the closure's estimated transform and the KISS-ICP poses, and paired with the nearest
scan of the reference map; pairs farther apart than the ground-truth radius are dropped. Only
the systems' own estimates are used for this, never the ground truth.

Both systems are scored identically at the scan level (``loop_ground_truth``, radius 4 m, 50
frames): precision = true pairs / reported pairs; recall = loop frames (frames that revisit a
place) with at least one true pair / all loop frames.

    python benchmarks/bench_mapclosures.py            # demo drive + first 1600 frames of KITTI 08
    python benchmarks/bench_mapclosures.py --drives demo --frames 300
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

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from seqlpd.data.groundtruth import LoopGroundTruth, loop_ground_truth  # noqa: E402
from seqlpd.online import LoopDetector  # noqa: E402
from seqlpd.plugins.registry import build  # noqa: E402

sys.path.insert(0, str(ROOT / "benchmarks"))

import _common  # noqa: E402

KITTI08 = ROOT.parent / "shared" / "data" / "kitti_poses" / "08.txt"


def score(pairs: np.ndarray, gt: LoopGroundTruth) -> dict[str, Any]:
    """Scan-level precision, recall and F1 of ``(query, match)`` pairs."""
    pairs = np.asarray(pairs, np.int64).reshape(-1, 2)
    ok = gt.is_match(pairs[:, 0], pairs[:, 1]) if len(pairs) else np.zeros(0, bool)
    hit = np.unique(pairs[ok, 0]) if len(pairs) else np.zeros(0, np.int64)
    loops = gt.n_loop_frames
    p = float(ok.mean()) if len(pairs) else float("nan")
    r = float(np.isin(hit, np.flatnonzero(gt.query_has_loop)).sum() / loops) if loops else 0.0
    f1 = 2 * p * r / (p + r) if len(pairs) and p + r > 0 else 0.0
    return {"pairs": len(pairs), "true_pairs": int(ok.sum()), "precision": p, "recall": r,
            "f1": f1, "loop_frames": loops, "query_frames_with_true_pair": int(hit.size)}


def timing(ms: np.ndarray) -> dict[str, float]:
    """Median, p95 and mean of per-frame milliseconds."""
    return {"ms_median": float(np.median(ms)), "ms_p95": float(np.percentile(ms, 95)),
            "ms_mean": float(ms.mean())}


def run_mapclosures(ds: Any, n: int, map_range: float = 100.0) -> dict[str, Any]:
    """MapClosures' own pipeline loop over ``n`` frames; local-map closures and timings.

    ``map_range`` is how far (m) the vehicle moves from a local map's origin before the map is
    closed; the pipeline ties it to KISS-ICP's ``max_range`` (100 m)."""
    from kiss_icp.config import KISSConfig
    from kiss_icp.kiss_icp import KissICP
    from map_closures.config import MapClosuresConfig
    from map_closures.map_closures import MapClosures
    from map_closures.voxel_map import VoxelMap

    cfg = MapClosuresConfig()
    closer = MapClosures(cfg)
    kcfg = KISSConfig()
    kcfg.mapping.voxel_size = 1.0  # as the MapClosures pipeline sets it
    kcfg.data.max_range = 100.0
    kcfg.data.deskew = False
    odom = KissICP(kcfg)
    local = VoxelMap(voxel_size=cfg.density_map_resolution, max_distance=kcfg.data.max_range)
    poses = np.zeros((n, 4, 4))
    map_pose, map_idx, start = np.eye(4), 0, 0
    origins: list[np.ndarray] = []
    ranges: list[tuple[int, int]] = []
    closures: list[tuple[int, int, np.ndarray, int]] = []
    ms = np.empty(n)
    odom_ms = np.empty(n)
    query_ms: list[float] = []
    empty = np.zeros(0)
    for i in range(n):
        pts = np.asarray(ds[i].points[:, :3], np.float64)
        t0 = time.perf_counter()
        frame, _ = odom.register_frame(pts, empty)
        poses[i] = odom.last_pose
        odom_ms[i] = (time.perf_counter() - t0) * 1000
        rel = np.linalg.inv(map_pose) @ poses[i]
        local.integrate_frame(frame, rel)
        if np.linalg.norm(rel[:3, 3]) > map_range or i == n - 1:
            t1 = time.perf_counter()
            cloud = local.point_cloud()
            found = closer.get_closures(map_idx, cloud)
            query_ms.append((time.perf_counter() - t1) * 1000)
            origins.append(map_pose.copy())
            ranges.append((start, i + 1))
            for c in found:
                if c.number_of_inliers > cfg.inliers_threshold:
                    closures.append((int(c.source_id), int(c.target_id), np.asarray(c.pose),
                                     int(c.number_of_inliers)))
            local.remove_far_away_points(rel[:3, 3])
            keep = local.point_cloud()
            local.clear()
            local.integrate_frame(keep, np.linalg.inv(poses[i]) @ map_pose)
            map_pose, start, map_idx = poses[i].copy(), i, map_idx + 1
        ms[i] = (time.perf_counter() - t0) * 1000
    return {"closures": closures, "origins": origins, "ranges": ranges, "odom": poses,
            "ms": ms, "odom_ms": odom_ms, "query_ms": np.asarray(query_ms)}


def scan_pair_closures(mc: dict[str, Any], radius: float) -> list[Any]:
    """MapClosures' local-map closures as scan closures with their estimated relative pose
    (query points into the match scan), composed from the closure's transform and the
    KISS-ICP poses only (never the ground truth)."""
    from seqlpd.types import Closure

    out = []
    odom, origins, ranges = mc["odom"], mc["origins"], mc["ranges"]
    for ref, qry, pose, _ in mc["closures"]:
        r0, r1 = ranges[ref]
        q0, q1 = ranges[qry]
        lr = np.linalg.inv(origins[ref]) @ odom[r0:r1]    # ref scans in the ref local map
        lq = np.linalg.inv(origins[qry]) @ odom[q0:q1]    # query scans in the query map
        ref_in_q = pose @ lr                               # ref scans in the query map
        d = np.linalg.norm(lq[:, None, :2, 3] - ref_in_q[None, :, :2, 3], axis=2)
        j = np.argmin(d, axis=1)
        for a in np.flatnonzero(d[np.arange(len(lq)), j] <= radius):
            q_i, r_i = q0 + a, r0 + j[a]
            t_r_q = np.linalg.inv(ref_in_q[j[a]]) @ lq[a]  # query scan into the ref scan
            if q_i > r_i:
                out.append(Closure(int(q_i), int(r_i), 1.0, True, False, t_r_q))
            else:
                out.append(Closure(int(r_i), int(q_i), 1.0, True, False, np.linalg.inv(t_r_q)))
    return out


def scan_pairs(mc: dict[str, Any], radius: float) -> np.ndarray:
    """Scan pairs ``(query, match)``, query the later scan, from MapClosures' local-map
    closures (see the module docstring and :func:`scan_pair_closures`)."""
    closures = scan_pair_closures(mc, radius)
    if not closures:
        return np.zeros((0, 2), np.int64)
    return np.unique(np.array([(c.query, c.match) for c in closures], np.int64), axis=0)


def run_seqlpd(ds: Any, n: int, descriptor: str, verifier: str) -> dict[str, Any]:
    """SeqLPD's LoopDetector fed frame by frame (the configuration of bench_online.py)."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from bench_online import online_config

    det = LoopDetector.from_config(online_config(descriptor), verifier=verifier,
                                   recluster="background", min_cluster_frames=100,
                                   recluster_every=200)
    ms = np.empty(n)
    for i in range(n):
        f = ds[i]
        t0 = time.perf_counter()
        det.add(f.points, timestamp=f.timestamp, pose=f.pose)
        ms[i] = (time.perf_counter() - t0) * 1000
    det.close()
    pairs = np.array([(c.query, c.match) for c in det.closures], np.int64).reshape(-1, 2)
    return {"pairs": pairs, "ms": ms, "stats": vars(det.stats)}


def drive(name: str, frames: int) -> tuple[Any, int]:
    """A simulated drive and how many of its frames to use."""
    if name == "demo":
        ds = build("dataset", "sim", route="demo", seed=7)
    elif name == "kitti08":
        if not KITTI08.is_file():
            raise FileNotFoundError(f"KITTI 08 poses not found at {KITTI08}")
        ds = build("dataset", "sim", trajectory=str(KITTI08), frames=frames or 1600, seed=8)
    else:
        raise ValueError(f"unknown drive {name!r}; valid: demo, kitti08")
    return ds, len(ds) if frames == 0 else min(frames, len(ds))


def raw_path(json_path: Path, drive: str, extent: float) -> Path:
    """Where MapClosures' raw local-map output of one drive and extent is saved."""
    return json_path.with_name(f"mapclosures_raw_{drive}_{extent:g}m.npz")


def main(argv: list[str] | None = None) -> None:
    """Run both systems on each drive and print one table."""
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--drives", nargs="+", default=["demo", "kitti08"])
    ap.add_argument("--frames", type=int, default=0, help="0 = all (kitti08: 1600)")
    ap.add_argument("--descriptor", default="m2dp")
    ap.add_argument("--verifier", default="gicp")
    ap.add_argument("--radius", type=float, default=4.0)
    ap.add_argument("--local-map-m", type=float, nargs="+", default=[100.0, 30.0],
                    help="local-map extents for MapClosures (its pipeline: 100 m; 30 m is a "
                    "variant that gives short drives enough local maps)")
    ap.add_argument("--skip-seqlpd", action="store_true")
    ap.add_argument("--min-gap", type=int, default=50)
    ap.add_argument("--json", type=Path, default=None,
                    help="rows; the raw MapClosures output goes beside it "
                    "(default: benchmarks/results/mapclosures.json)")
    _common.add_setup_only(ap)
    args = ap.parse_args(argv)
    args.json = _common.prepare_output(args.json or _common.RESULTS / "mapclosures.json")
    for name in args.drives:
        for extent in args.local_map_m:
            _common.prepare_output(raw_path(args.json, name, extent))
    if args.setup_only:
        return
    import kiss_icp
    import map_closures
    import torch

    mc_version = getattr(map_closures, "__version__", "?")
    print(f"machine: {os.cpu_count()} CPUs, torch threads {torch.get_num_threads()}, "
          f"kiss-icp {kiss_icp.__version__}, map_closures {mc_version}, "
          f"load average {os.getloadavg()}", flush=True)
    rows = []
    for name in args.drives:
        ds, n = drive(name, args.frames)
        poses = ds.poses[:n]
        gt = loop_ground_truth(poses, radius=args.radius, min_gap_frames=args.min_gap)
        print(f"{name}: {n} frames, {gt.n_loop_frames} loop frames", flush=True)
        for extent in args.local_map_m:
            mc = run_mapclosures(ds, n, extent)
            mc_pairs = scan_pairs(mc, args.radius)
            # the raw local-map output, so the scan-pair conversion can be re-derived offline
            np.savez_compressed(raw_path(args.json, name, extent),
                                odom=mc["odom"], origins=np.asarray(mc["origins"]),
                                ranges=np.asarray(mc["ranges"]),
                                closures=np.asarray([(a, b, k) for a, b, _, k in mc["closures"]]),
                                closure_poses=np.asarray([t for _, _, t, _ in mc["closures"]]))
            inv_pairs = scan_pairs({**mc, "closures": [(a, b, np.linalg.inv(t), k) for
                                                       a, b, t, k in mc["closures"]]}, args.radius)
            odom_err = np.linalg.norm(mc["odom"][:, :3, 3] - (np.linalg.inv(poses[0]) @ poses)
                                      [:, :3, 3], axis=1)
            row_mc = {"drive": name, "system": f"MapClosures + KISS-ICP ({extent:g} m maps)",
                      "frames": n, **score(mc_pairs, gt), **timing(mc["ms"]),
                      "odometry_ms_median": float(np.median(mc["odom_ms"])),
                      "odometry_final_drift_m": float(odom_err[-1]),
                      "local_maps": len(mc["ranges"]), "local_map_closures": len(mc["closures"]),
                      "get_closures_ms_median": float(np.median(mc["query_ms"])),
                      "local_map_closure_list": [(a, b, k) for a, b, _, k in mc["closures"]],
                      "pairs_if_pose_were_inverted": len(inv_pairs)}
            print(json.dumps(row_mc), flush=True)
            rows.append(row_mc)
        if not args.skip_seqlpd:
            sq = run_seqlpd(ds, n, args.descriptor, args.verifier)
            row_sq = {"drive": name, "system": f"SeqLPD {args.descriptor} + {args.verifier}",
                      "frames": n, **score(sq["pairs"], gt), **timing(sq["ms"]),
                      "stats": sq["stats"]}
            print(json.dumps(row_sq), flush=True)
            rows.append(row_sq)
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(rows, indent=2))
    print(f"\nload average at the end: {os.getloadavg()}")
    print("| drive | system | frames | precision | recall | F1 | pairs | ms/frame median | p95 "
          "| mean |\n|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['drive']} | {r['system']} | {r['frames']} | {r['precision']:.3f} | "
              f"{r['recall']:.3f} | {r['f1']:.3f} | {r['pairs']} | {r['ms_median']:.1f} | "
              f"{r['ms_p95']:.1f} | {r['ms_mean']:.1f} |")


if __name__ == "__main__":
    main()
