"""KISS-ICP's registration (PyPI ``kiss-icp``) as ``seqlpd slam``'s odometry, scan by scan.

KISS-ICP is imported when the odometry is built. Its registration runs on one thread, so the
same scans give the same poses whatever the machine's load (``max_num_threads: 1``): its
parallel reduction sums in an order that depends on thread timing.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from seqlpd.errors import InputError


class KissOdometry:
    """Sensor poses from KISS-ICP (point-to-point ICP against a voxel map, adaptive
    threshold), one :meth:`register` call per scan."""

    def __init__(self, *, max_range: float = 100.0, min_range: float = 0.0,
                 voxel_size: float | None = None, deskew: bool = False) -> None:
        try:
            from kiss_icp.config.parser import KISSConfig
            from kiss_icp.kiss_icp import KissICP
        except ImportError as exc:
            raise InputError("seqlpd slam needs KISS-ICP for odometry: pip install "
                             "'seqlpd[slam]' (PyPI kiss-icp)") from exc
        cfg = KISSConfig(data={"max_range": max_range, "min_range": min_range,
                               "deskew": deskew},
                         registration={"max_num_threads": 1},
                         mapping={"voxel_size": voxel_size or max_range / 100.0})
        self._icp: Any = KissICP(cfg)

    def register(self, points: np.ndarray) -> np.ndarray:
        """Register one ``(N, >=3)`` scan; returns its ``4x4`` sensor-to-world pose."""
        xyz = np.ascontiguousarray(np.asarray(points)[:, :3], dtype=np.float64)
        self._icp.register_frame(xyz, np.zeros(len(xyz)))
        return np.asarray(self._icp.last_pose, dtype=np.float64).copy()
