"""The descriptor extractor interface: point clouds in, ``(B, D)`` float32 out."""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Sequence
from typing import ClassVar

import numpy as np

from seqlpd.core.component import Component
from seqlpd.errors import InputError


class DescriptorExtractor(Component):
    """Turns point clouds into global place descriptors.

    Implement :meth:`_describe` for a batch of already-validated clouds; callers use
    :meth:`describe`, which checks inputs and outputs. ``dim`` is the descriptor length.
    """

    kind: ClassVar[str] = "descriptor"
    min_points: ClassVar[int] = 1

    @property
    @abstractmethod
    def dim(self) -> int:
        """Length D of one descriptor."""

    @abstractmethod
    def _describe(self, clouds: list[np.ndarray]) -> np.ndarray:
        """Describe validated ``(N_i, >=3)`` float clouds; return ``(B, dim)``."""

    def describe(self, clouds: Sequence[np.ndarray] | np.ndarray) -> np.ndarray:
        """Describe a batch of clouds: a ``(B, N, C)`` array or a list of ``(N_i, C)`` arrays."""
        batch = check_clouds(clouds, min_points=self.min_points, who=self.name)
        out = np.asarray(self._describe(batch), dtype=np.float32)
        if out.shape != (len(batch), self.dim):
            raise InputError(f"descriptor '{self.name}' returned shape {out.shape}, "
                             f"expected ({len(batch)}, {self.dim})")
        return out

    def describe_one(self, cloud: np.ndarray) -> np.ndarray:
        """Describe a single ``(N, C)`` cloud; returns ``(dim,)``."""
        return self.describe([cloud])[0]


def check_clouds(clouds: Sequence[np.ndarray] | np.ndarray, *, min_points: int,
                 who: str) -> list[np.ndarray]:
    """Validate a batch of clouds and return them as a list of float arrays."""
    if isinstance(clouds, np.ndarray):
        if clouds.ndim == 2:
            raise InputError(f"{who}: got a single (N, C) cloud; pass a batch [cloud] "
                             f"or a (B, N, C) array")
        batch = list(clouds)
    else:
        batch = list(clouds)
    if not batch:
        raise InputError(f"{who}: empty batch of clouds")
    out = []
    for i, cloud in enumerate(batch):
        arr = np.asarray(cloud)
        if arr.ndim != 2 or arr.shape[1] < 3:
            raise InputError(f"{who}: cloud {i} has shape {arr.shape}; expected (N, 3) or (N, 4)")
        if arr.shape[0] < min_points:
            raise InputError(f"{who}: cloud {i} has {arr.shape[0]} points; "
                             f"at least {min_points} are needed")
        if not np.isfinite(arr[:, :3]).all():
            bad = int((~np.isfinite(arr[:, :3])).any(axis=1).sum())
            raise InputError(f"{who}: cloud {i} has {bad} points with NaN or inf coordinates; "
                             f"drop them first (the readers do and report the count)")
        out.append(arr)
    return out
