"""A tiny point-set world for pipeline tests that must not depend on the simulator."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from seqlpd.core.dataset import Dataset
from seqlpd.types import Frame
from tests.synthetic import route_with_loops


class PointWorld(Dataset):
    """Scans cut from a fixed random scene around each pose of a looping route."""

    name: ClassVar[str] = "test_point_world"

    def __init__(self, n_lap: int = 120, seed: int = 0, radius: float = 25.0) -> None:
        super().__init__()
        rng = np.random.default_rng(seed)
        xy = route_with_loops(n_lap, spacing=1.5)
        lo, hi = xy.min(0) - radius, xy.max(0) + radius
        n = 40000
        pts = np.c_[rng.uniform(lo, hi, (n, 2)), rng.gamma(2.0, 1.5, n)]
        self.scene = pts.astype(np.float32)
        heading = np.arctan2(*np.gradient(xy, axis=0)[:, ::-1].T)
        self._poses = np.tile(np.eye(4), (len(xy), 1, 1))
        c, s = np.cos(heading), np.sin(heading)
        self._poses[:, 0, 0], self._poses[:, 0, 1] = c, -s
        self._poses[:, 1, 0], self._poses[:, 1, 1] = s, c
        self._poses[:, :2, 3] = xy
        self.radius = radius
        self.rng_seed = seed

    def __len__(self) -> int:
        return len(self._poses)

    def __getitem__(self, index: int) -> Frame:
        pose = self._poses[index]
        d = np.linalg.norm(self.scene[:, :2] - pose[:2, 3], axis=1)
        local = self.scene[d < self.radius] - pose[:3, 3]
        pts = local @ pose[:3, :3]  # world -> sensor: R^T (p - t)
        noise = np.random.default_rng(self.rng_seed + index).normal(0, 0.02, pts.shape)
        return Frame(index, (pts + noise).astype(np.float32), index * 0.1, pose)

    @property
    def poses(self) -> np.ndarray:
        return self._poses

    @property
    def timestamps(self) -> np.ndarray:
        return np.arange(len(self)) * 0.1
