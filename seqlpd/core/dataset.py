"""The dataset interface: a sized, indexable sequence of frames."""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Iterator
from typing import ClassVar

import numpy as np

from seqlpd.core.component import Component
from seqlpd.types import Frame


class Dataset(Component):
    """A sequence of LiDAR frames, with timestamps and poses where known.

    ``poses`` are sensor-to-world 4x4 matrices in the LiDAR frame.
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
    def timestamps(self) -> np.ndarray | None:
        """``(N,)`` seconds, or None when unknown."""
        return None

    def __iter__(self) -> Iterator[Frame]:
        for i in range(len(self)):
            yield self[i]
