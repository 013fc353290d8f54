"""M2DP speed: seqlpd's vectorised M2DP against PyPI ``m2dp`` 0.1.2, side by side in one run.

    pip install m2dp==0.1.2 --no-deps   # the baseline, for benchmarking only (needs sklearn)
    python benchmarks/bench_m2dp.py [--repeats 15]

Both run on the same real KITTI clouds (4096-point cuts and full ~124k-point scans from
../shared/data), interleaved call by call so that load from other processes hits both alike,
and both with BLAS held to one thread (a spinning BLAS pool on a loaded machine slows PyPI's
many small products several-fold, which would flatter seqlpd). Prints median wall-clock ms per
cloud and the ratio, the same for CPU time (less sensitive to other processes taking the
cores), and the load average before and after.
"""

from __future__ import annotations

import argparse
import functools
import os
import platform
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from seqlpd.descriptors.m2dp import M2DP

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _common

SCANS = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "kitti_scans" / "sequences"


def load(seq: str, frame: int, n_points: int | None) -> np.ndarray:
    """A KITTI scan's xyz as float64, cut to ``n_points`` random points when given."""
    pts = np.fromfile(SCANS / seq / "velodyne" / f"{frame:06d}.bin", dtype=np.float32)
    xyz = pts.reshape(-1, 4)[:, :3].astype(np.float64)
    if n_points is not None:
        xyz = xyz[np.random.default_rng(frame).choice(len(xyz), n_points, replace=False)]
    return xyz


def timed(fn: Callable[[], object]) -> tuple[float, float]:
    """Wall-clock and CPU milliseconds of one call."""
    wall, cpu = time.perf_counter(), time.process_time()
    fn()
    return (time.perf_counter() - wall) * 1e3, (time.process_time() - cpu) * 1e3


def load_average() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg()) if hasattr(os, "getloadavg") else "?"


def machine() -> str:
    try:
        import torch
        threads = str(torch.get_num_threads())
    except ImportError:
        threads = "torch not installed"
    affinity = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else "?"
    return (f"{platform.processor() or platform.machine()}, cpu_count={os.cpu_count()}, "
            f"usable cpus={affinity}, torch threads={threads} (unused here), "
            f"numpy {np.__version__}, python {platform.python_version()}")


def main(argv: list[str] | None = None) -> int:
    """Time both implementations on the same clouds and print a table (writes no files)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15, help="timed calls per cloud and method")
    _common.add_setup_only(parser)
    args = parser.parse_args(argv)
    if args.setup_only:
        return 0
    try:
        import m2dp as pypi_m2dp
    except ImportError:
        print("PyPI m2dp is not installed: pip install m2dp==0.1.2 --no-deps", file=sys.stderr)
        return 2
    if not SCANS.exists():
        print(f"real KITTI scans not found at {SCANS}", file=sys.stderr)
        return 2
    ours = M2DP()
    print(f"machine: {machine()}")
    print(f"baseline: PyPI m2dp {getattr(pypi_m2dp, '__version__', '0.1.2 (no __version__)')}")
    cases = [("4096 points", [load(s, f, 4096) for s, f in (("00", 0), ("00", 5), ("05", 2))]),
             ("full scan", [load("00", 0, None), load("05", 9, None)])]
    print(f"load average before: {load_average()}; BLAS held to 1 thread for both")
    print(f"{'clouds':<12} {'points':>8} {'seqlpd ms':>10} {'PyPI ms':>9} {'ratio':>7} "
          f"{'seqlpd cpu':>11} {'PyPI cpu':>9} {'ratio':>7} {'max |diff|':>11}")
    for label, clouds in cases:
        t_ours: list[tuple[float, float]] = []
        t_pypi: list[tuple[float, float]] = []
        diff = 0.0
        with threadpool_limits(limits=1, user_api="blas"):
            for cloud in clouds:
                mine = ours.describe_one(cloud)
                theirs = np.asarray(pypi_m2dp.M2DP(cloud)[0])
                # PyPI leaves the SVD sign open: compare after giving it seqlpd's sign.
                theirs = theirs * (1.0 if theirs.sum() >= 0 else -1.0)
                diff = max(diff, float(np.abs(mine - theirs).max()))
                for _ in range(args.repeats):
                    t_ours.append(timed(functools.partial(ours.describe_one, cloud)))
                    t_pypi.append(timed(functools.partial(pypi_m2dp.M2DP, cloud)))
        (mo, co), (mp, cp) = np.median(t_ours, axis=0), np.median(t_pypi, axis=0)
        npts = int(np.median([len(c) for c in clouds]))
        print(f"{label:<12} {npts:>8} {mo:>10.2f} {mp:>9.2f} {mp / mo:>6.1f}x "
              f"{co:>11.2f} {cp:>9.2f} {cp / co:>6.1f}x {diff:>11.2e}")
    print(f"load average after: {load_average()}")
    print(f"(medians over {args.repeats} interleaved calls per cloud; the machine is shared, "
          f"so expect about +-30% run to run in wall-clock time)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
