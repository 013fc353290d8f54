"""KISS-ICP's registration (PyPI ``kiss-icp``) as ``seqlpd slam``'s odometry, scan by scan.

KISS-ICP is imported when the odometry is built. Its registration runs on one thread by
default, so the same scans give the same poses whatever the machine's load: its parallel
reduction (``max_num_threads`` above 1) sums in an order that depends on thread timing, and
two runs then differ in the last bits of their poses, which can tip a later threshold.

Scans go in without per-point timestamps. With deskewing off KISS-ICP does not use them,
yet its preprocessor converts them to a C++ vector one Python float at a time: for a
125,000-point HDL-64 scan that took longer than the range filter it feeds, so passing none
saves that time and gives the same poses (``benchmarks/bench_kiss_preprocess.py``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from seqlpd.errors import InputError

#: ``seqlpd slam``'s KISS-ICP map, chosen on the tuning drives kitti05:11 and kitti08:21 at
#: 3 m per frame (docs/slam.md): 1.5 m voxels of at most 10 points register in about half the
#: time of KISS-ICP's default map (1 m, 20 points), with the same closures and no worse ATE
SLAM_VOXEL_SIZE = 1.5
SLAM_MAX_POINTS_PER_VOXEL = 10


class KissOdometry:
    """Sensor poses from KISS-ICP (point-to-point ICP against a voxel map, adaptive
    threshold), one :meth:`register` call per scan."""

    def __init__(self, *, max_range: float = 100.0, min_range: float = 0.0,
                 voxel_size: float | None = None, max_points_per_voxel: int = 20,
                 deskew: bool = False, threads: int = 1) -> None:
        if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
            raise InputError(f"odometry threads must be an integer >= 1, got {threads!r}")
        if (isinstance(max_points_per_voxel, bool) or not isinstance(max_points_per_voxel, int)
                or max_points_per_voxel < 1):
            raise InputError(f"odometry max_points_per_voxel must be an integer >= 1, got "
                             f"{max_points_per_voxel!r}")
        if voxel_size is not None and not voxel_size > 0:
            raise InputError(f"odometry voxel_size must be > 0 metres (or None for "
                             f"max_range / 100), got {voxel_size!r}")
        try:
            from kiss_icp.config.parser import KISSConfig
            from kiss_icp.kiss_icp import KissICP
        except ImportError as exc:
            raise InputError("seqlpd slam needs KISS-ICP for odometry: pip install "
                             "'seqlpd[slam]' (PyPI kiss-icp)") from exc
        cfg = KISSConfig(data={"max_range": max_range, "min_range": min_range,
                               "deskew": deskew},
                         registration={"max_num_threads": threads},
                         mapping={"voxel_size": voxel_size or max_range / 100.0,
                                  "max_points_per_voxel": max_points_per_voxel})
        self._icp: Any = KissICP(cfg)

    def register(self, points: np.ndarray) -> np.ndarray:
        """Register one ``(N, >=3)`` scan; returns its ``4x4`` sensor-to-world pose."""
        xyz = np.ascontiguousarray(np.asarray(points)[:, :3], dtype=np.float64)
        # deskewing off: KISS-ICP ignores timestamps, and an empty array costs nothing to pass
        stamps = np.zeros(len(xyz) if self._icp.config.data.deskew else 0)
        self._icp.register_frame(xyz, stamps)
        return np.asarray(self._icp.last_pose, dtype=np.float64).copy()
