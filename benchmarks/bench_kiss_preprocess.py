"""KISS-ICP's registration of a scan with per-point timestamps against without them.

Why ``KissOdometry`` passes no timestamps: with deskewing off KISS-ICP (1.3) ignores them,
but its preprocessor converts them to a C++ vector one Python float at a time, which on a
full HDL-64 scan took longer than the rest of its preprocessing. Two KISS-ICP instances
register the same consecutive scans (every third scan of a simulated demo drive, seed 300),
one with ``np.zeros(N)`` timestamps as KISS-ICP's own pipeline passes them, one with an
empty array; the scans alternate between them. Prints, per sensor, the median time per
registration of each and the ratio, and checks that both give bit-identical poses.

    python benchmarks/bench_kiss_preprocess.py [--scans 60]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import _common


def main(argv: list[str] | None = None) -> int:
    """Print one row per sensor."""
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--scans", type=int, default=60)
    _common.add_setup_only(ap)
    args = ap.parse_args(argv)
    if args.scans < 2:
        ap.error(f"--scans must be >= 2, got {args.scans}")
    if args.setup_only:
        return 0
    from seqlpd.data.kitti import KittiOdometry
    from seqlpd.sim import cached_sequence
    from seqlpd.slam.kiss import SLAM_MAX_POINTS_PER_VOXEL, SLAM_VOXEL_SIZE, KissOdometry

    print(_common.machine(f"numpy {np.__version__}"))
    print(f"{'scan':7s} {'points':>7s} {'with timestamps ms':>19s} {'without ms':>11s} "
          f"{'ratio':>6s}")
    for sensor in ("vlp16", "hdl64"):
        data = KittiOdometry(path=str(cached_sequence(seed=300, frames=3 * args.scans,
                                                      route="demo", sensor=sensor)))
        scans = [np.ascontiguousarray(data[i].points[:, :3], dtype=np.float64)
                 for i in range(0, 3 * args.scans, 3)]
        kiss = {"voxel_size": SLAM_VOXEL_SIZE, "max_points_per_voxel": SLAM_MAX_POINTS_PER_VOXEL}
        # KISS-ICP's own call with per-point timestamps, against KissOdometry's
        icp, odometry = KissOdometry(**kiss)._icp, KissOdometry(**kiss)
        ms: dict[str, list[float]] = {"with": [], "without": []}
        for s in scans:
            t0 = time.perf_counter()
            icp.register_frame(s, np.zeros(len(s)))
            t1 = time.perf_counter()
            pose = odometry.register(s)
            t2 = time.perf_counter()
            ms["with"].append((t1 - t0) * 1000.0)
            ms["without"].append((t2 - t1) * 1000.0)
            if not np.array_equal(icp.last_pose, pose):
                raise SystemExit(f"{sensor}: the poses differ; the shortcut is not exact here")
        a, b = (float(np.median(ms[k][1:])) for k in ("with", "without"))
        print(f"{sensor:7s} {np.median([len(s) for s in scans]):7.0f} {a:19.1f} {b:11.1f} "
              f"{a / b:6.2f}")
    print("poses: bit-identical on every scan")
    return 0


if __name__ == "__main__":
    sys.exit(main())
