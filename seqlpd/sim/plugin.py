"""Default plugin registering the ``sim`` dataset: a simulated drive, built and cached."""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np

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


class SimDataset(Dataset[SimDatasetParams]):
    """A simulated sequence (cached in the user cache), read back with the KITTI reader."""

    name: ClassVar[str] = "sim"
    summary: ClassVar[str] = "simulated LiDAR drive (procedural world, VLP-16/HDL-64)"

    def __init__(self, **params: object) -> None:
        super().__init__(**params)
        from seqlpd.data.kitti import KittiOdometry
        from seqlpd.sim.cache import cached_sequence
        p = self.params
        self.folder = cached_sequence(seed=p.seed, frames=p.frames, route=p.route,
                                      trajectory=p.trajectory, sensor=p.sensor)
        self._reader = KittiOdometry(path=str(self.folder))

    def __len__(self) -> int:
        return len(self._reader)

    def __getitem__(self, index: int) -> Frame:
        return self._reader[index]

    @property
    def poses(self) -> np.ndarray | None:
        """LiDAR-frame poses, as recovered by the KITTI reader."""
        return self._reader.poses

    @property
    def timestamps(self) -> np.ndarray | None:
        """Seconds, 10 Hz."""
        return self._reader.timestamps


@hookimpl
def register_datasets(register: Register) -> None:
    """Register the simulator dataset."""
    register(SimDataset)
