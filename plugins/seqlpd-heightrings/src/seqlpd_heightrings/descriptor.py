"""Height rings: a rotation-invariant histogram of point heights per range ring.

The ground plane around the sensor is cut into ``num_rings`` rings of equal width up to
``max_range``; the heights ``z + sensor_height`` from 0 to ``max_height`` into ``num_bins``
equal bins. Each ring's row counts its points per height bin, divided by the number of points
described, so the descriptor does not change when the sensor turns about its vertical axis
and hardly changes with point density. Points outside the rings or the height range are not
counted (the count is logged at debug level).
"""

from __future__ import annotations

import logging
from typing import ClassVar

import numpy as np
from pydantic import Field, model_validator

from seqlpd import DescriptorExtractor, Params

logger = logging.getLogger(__name__)


class HeightRingsParams(Params):
    """Height rings parameters."""

    num_rings: int = Field(16, ge=1, le=1000, description="rings from the sensor out")
    num_bins: int = Field(8, ge=1, le=1000, description="height bins per ring")
    max_range: float = Field(60.0, gt=0, description="outer radius of the last ring, metres")
    max_height: float = Field(8.0, gt=0, description="top of the last height bin, metres")
    sensor_height: float = Field(1.73, description="added to z so the ground is near 0, metres")

    @model_validator(mode="after")
    def _check(self) -> HeightRingsParams:
        if self.num_rings * self.num_bins > 100_000:
            raise ValueError(f"num_rings x num_bins = {self.num_rings * self.num_bins}; "
                             f"at most 100000 cells")
        return self


class HeightRings(DescriptorExtractor[HeightRingsParams]):
    """Per-ring histograms of point heights; invariant to the sensor's yaw."""

    name: ClassVar[str] = "height_rings"
    summary: ClassVar[str] = "per-ring height histograms (rotation invariant, example plugin)"
    invariances: ClassVar[tuple[str, ...]] = ("yaw",)

    @property
    def dim(self) -> int:
        """``num_rings * num_bins``."""
        return self.params.num_rings * self.params.num_bins

    def _describe(self, clouds: list[np.ndarray]) -> np.ndarray:
        return np.stack([self._one(np.asarray(c[:, :3], dtype=np.float64)) for c in clouds])

    def _one(self, xyz: np.ndarray) -> np.ndarray:
        p = self.params
        ring = np.floor(np.hypot(xyz[:, 0], xyz[:, 1]) * (p.num_rings / p.max_range))
        height = np.floor((xyz[:, 2] + p.sensor_height) * (p.num_bins / p.max_height))
        inside = (ring < p.num_rings) & (height >= 0) & (height < p.num_bins)
        if not inside.all():
            logger.debug("height_rings: %d of %d points lie outside the rings or the height "
                         "range", int((~inside).sum()), inside.size)
        cell = ring[inside].astype(np.int64) * p.num_bins + height[inside].astype(np.int64)
        counts = np.bincount(cell, minlength=self.dim).astype(np.float64)
        return counts / len(xyz)
