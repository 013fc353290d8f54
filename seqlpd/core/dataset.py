"""The dataset interface: a sized, indexable sequence of frames."""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Iterator
from typing import ClassVar

import numpy as np

from seqlpd.core.component import Component, P
from seqlpd.types import Frame


class Dataset(Component[P]):
    """A sequence of LiDAR frames, with timestamps and poses where known.

    ``poses`` are sensor-to-world 4x4 matrices in the LiDAR frame. A dataset that knows
    where each frame was but not its orientation (e.g. a PointNetVLAD run) overrides
    ``positions`` instead; by default they are the poses' translations.
    """

    kind: ClassVar[str] = "dataset"

    @abstractmethod
    def __len__(self) -> int:
        """Number of frames."""

    @abstractmethod
    def __getitem__(self, index: int) -> Frame:
        """Frame ``index`` (negative indices count from the end)."""

    @property
    def poses(self) -> np.ndarray | None:
        """``(N, 4, 4)`` LiDAR poses, or None when unknown."""
        return None

    @property
    def positions(self) -> np.ndarray | None:
        """``(N, 3)`` or ``(N, 2)`` positions, or None when unknown."""
        poses = self.poses
        return None if poses is None else np.asarray(poses)[:, :3, 3]

    @property
    def descriptors(self) -> np.ndarray | None:
        """``(N, D)`` global descriptors computed elsewhere, when the dataset carries them
        (read by the ``precomputed`` descriptor); None for a dataset of scans."""
        return None

    @property
    def timestamps(self) -> np.ndarray | None:
        """``(N,)`` seconds, or None when unknown."""
        return None

    def __iter__(self) -> Iterator[Frame]:
        for i in range(len(self)):
            yield self[i]
