"""``bev_polar``: a yaw-invariant descriptor of a scan's bird's-eye-view density.

The points within ``max_range`` are binned into ``rings`` x ``sectors`` polar cells around the
sensor, weighted by their intensity column when ``weight: intensity`` (the BEV images' cell
values) or counted. Each ring's row is then replaced by the magnitudes of its discrete
Fourier transform over the sectors: a turn of the scan about z shifts the sectors circularly
and leaves these magnitudes unchanged, so a road driven the other way gives the same
descriptor. Rows are scaled to unit length (density falls with range). Works on raw 3D scans
(projected to the ground plane) and on BEV density images (``bev_images`` dataset).
"""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic import Field

from seqlpd.core.component import Params
from seqlpd.core.descriptor import DescriptorExtractor


class BEVPolarParams(Params):
    """Parameters of :class:`BEVPolar`."""

    rings: int = Field(20, ge=1, le=200)
    sectors: int = Field(60, ge=4, le=720)
    max_range: float = Field(30.0, gt=0, description="metres (the BEV images reach 30 m)")
    min_range: float = Field(1.0, ge=0, description="ignore the vehicle's own returns")
    weight: Literal["count", "intensity"] = Field(
        "count", description="count points, or sum their 4th column (BEV images' density)")
    log: bool = Field(True, description="log(1 + density), so dense near cells do not "
                      "dominate")


class BEVPolar(DescriptorExtractor[BEVPolarParams]):
    """Ring-wise Fourier magnitudes of a polar BEV density grid (yaw invariant)."""

    name: ClassVar[str] = "bev_polar"
    summary: ClassVar[str] = "polar BEV density, ring-wise FFT magnitudes (yaw invariant)"
    invariances: ClassVar[tuple[str, ...]] = ("yaw",)

    @property
    def dim(self) -> int:
        """``rings * (sectors // 2 + 1)``."""
        return self.params.rings * (self.params.sectors // 2 + 1)

    def polar_grid(self, cloud: np.ndarray) -> np.ndarray:
        """The ``(rings, sectors)`` density grid of one cloud."""
        p = self.params
        r = np.hypot(cloud[:, 0], cloud[:, 1])
        keep = (r >= p.min_range) & (r < p.max_range)
        r = r[keep]
        a = np.arctan2(cloud[keep, 1], cloud[keep, 0])
        ring = np.minimum((r / p.max_range * p.rings).astype(np.int64), p.rings - 1)
        sector = np.minimum(((a + np.pi) / (2 * np.pi) * p.sectors).astype(np.int64),
                            p.sectors - 1)
        w = cloud[keep, 3].astype(np.float64) if (p.weight == "intensity" and
                                                   cloud.shape[1] > 3) else None
        grid = np.bincount(ring * p.sectors + sector, weights=w,
                           minlength=p.rings * p.sectors).reshape(p.rings, p.sectors)
        return np.log1p(grid) if p.log else grid

    def _describe(self, clouds: list[np.ndarray]) -> np.ndarray:
        out = np.empty((len(clouds), self.dim), np.float32)
        for i, cloud in enumerate(clouds):
            mag = np.abs(np.fft.rfft(self.polar_grid(cloud), axis=1))
            norm = np.linalg.norm(mag, axis=1, keepdims=True)
            mag = np.divide(mag, norm, out=np.zeros_like(mag), where=norm > 0)
            out[i] = mag.ravel() / np.sqrt(self.params.rings)
        return out
