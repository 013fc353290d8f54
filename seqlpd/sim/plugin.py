"""Default plugin registering the ``sim`` dataset: a simulated drive, built and cached."""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic import Field

from seqlpd.core.component import Params
from seqlpd.core.dataset import Dataset
from seqlpd.plugins.hookspecs import Register, hookimpl
from seqlpd.types import Frame


class SimDatasetParams(Params):
    """Parameters of :class:`SimDataset`."""

    seed: int = 0
    frames: int = 0
    """Number of scans; 0 means the whole demo route or trajectory."""
    route: Literal["procedural", "demo", "kitti"] = "demo"
    trajectory: str | None = None
    """A KITTI camera poses file to drive along (implies route 'kitti')."""
    sensor: Literal["vlp16", "hdl64"] = "vlp16"
    stride: int = Field(1, ge=1, description="use every stride-th scan of the drive (3: about "
                        "3 m per frame instead of 1 m)")


class SimDataset(Dataset[SimDatasetParams]):
    """A simulated sequence (cached in the user cache), read back with the KITTI reader."""

    name: ClassVar[str] = "sim"
    summary: ClassVar[str] = "simulated LiDAR drive (procedural world, VLP-16/HDL-64)"

    def __init__(self, **params: object) -> None:
        super().__init__(**params)
        from seqlpd.data.kitti import KittiOdometry
        from seqlpd.sim.cache import cached_sequence, stored_stride
        p = self.params
        self.folder = cached_sequence(seed=p.seed, frames=p.frames, route=p.route,
                                      trajectory=p.trajectory, sensor=p.sensor,
                                      stride=p.stride)
        self._reader = KittiOdometry(path=str(self.folder))
        # the whole drive's folder is read every stride-th scan; a strided one holds only those
        self._step = p.stride // stored_stride(self.folder)

    def __len__(self) -> int:
        return -(-len(self._reader) // self._step)

    def __getitem__(self, index: int) -> Frame:
        i = range(len(self))[index]
        f = self._reader[i * self._step]
        return Frame(i, f.points, f.timestamp, f.pose)

    @property
    def poses(self) -> np.ndarray | None:
        """LiDAR-frame poses, as recovered by the KITTI reader."""
        poses = self._reader.poses
        return None if poses is None else poses[::self._step]

    @property
    def timestamps(self) -> np.ndarray | None:
        """Seconds, 10 Hz (times ``stride``)."""
        t = self._reader.timestamps
        return None if t is None else t[::self._step]


@hookimpl
def register_datasets(register: Register) -> None:
    """Register the simulator dataset."""
    register(SimDataset)
