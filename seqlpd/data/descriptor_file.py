"""Descriptors computed elsewhere as a dataset: an ``(N, D)`` ``.npy`` aligned row by row with
a KITTI-style poses file (LiDAR poses, 12 numbers per line) and optional timestamps.

Such a sequence has no point clouds; the ``precomputed`` descriptor takes its rows as they
are, so descriptors from another network run through clustering, matching and evaluation like
seqlpd's own (``configs/kitti05_overlaptransformer.yaml``).
"""

from __future__ import annotations

from pathlib import Path
from typing import ClassVar

import numpy as np
from pydantic import Field

from seqlpd.core.component import Params
from seqlpd.core.dataset import Dataset
from seqlpd.errors import DataError
from seqlpd.types import Frame


class DescriptorFileParams(Params):
    """Parameters of :class:`DescriptorFile`."""

    path: str = Field(description="(N, D) float .npy of descriptors, one row per frame")
    poses: str | None = Field(None, description="LiDAR poses, one line of 12 numbers per "
                              "frame; default: poses.txt beside the .npy")
    times: str | None = Field(None, description="timestamps, one per line (optional)")
    period: float = Field(0.1, gt=0, description="seconds between frames when no times are "
                          "given (KITTI: 0.1)")


class DescriptorFile(Dataset[DescriptorFileParams]):
    """Precomputed global descriptors with their poses; frames carry no points."""

    name: ClassVar[str] = "descriptor_file"
    summary: ClassVar[str] = "precomputed (N, D) descriptors (.npy) with KITTI-style poses"

    def __init__(self, **params: object) -> None:
        super().__init__(**params)
        from seqlpd.data.poses import read_kitti_poses, read_times

        p = self.params
        path = Path(p.path).expanduser()
        if not path.is_file():
            raise DataError(f"{path}: no such descriptor file")
        try:
            desc = np.load(path, allow_pickle=False)
        except (ValueError, OSError) as exc:
            raise DataError(f"{path}: not a NumPy .npy array ({exc})") from exc
        if desc.ndim != 2 or desc.shape[0] == 0 or desc.shape[1] == 0 or \
                not np.issubdtype(desc.dtype, np.floating):
            raise DataError(f"{path}: expected a non-empty (N, D) float array, got shape "
                            f"{desc.shape} and dtype {desc.dtype}")
        bad = np.flatnonzero(~np.isfinite(desc).all(axis=1))
        if bad.size:
            raise DataError(f"{path}: {bad.size} rows hold NaN or inf (first: row {bad[0]})")
        poses_path = Path(p.poses).expanduser() if p.poses else path.parent / "poses.txt"
        poses = read_kitti_poses(poses_path)
        if len(poses) != len(desc):
            raise DataError(f"{path}: {len(desc)} descriptor rows but {len(poses)} poses in "
                            f"{poses_path}; they must align row by row")
        times = None
        if p.times is not None:
            times = read_times(p.times)
            if len(times) != len(desc):
                raise DataError(f"{p.times}: {len(times)} timestamps for {len(desc)} "
                                f"descriptor rows in {path}")
        self._desc = np.ascontiguousarray(desc, dtype=np.float32)
        self._poses = poses
        self._times = times if times is not None else np.arange(len(desc)) * p.period

    def __len__(self) -> int:
        return len(self._desc)

    def __getitem__(self, index: int) -> Frame:
        i = range(len(self))[index]
        return Frame(i, np.zeros((0, 3), np.float32), float(self._times[i]), self._poses[i])

    @property
    def poses(self) -> np.ndarray:
        """The frames' LiDAR poses."""
        return self._poses

    @property
    def timestamps(self) -> np.ndarray:
        """Seconds of each frame."""
        return self._times

    @property
    def descriptors(self) -> np.ndarray:
        """The ``(N, D)`` float32 descriptors."""
        return self._desc
