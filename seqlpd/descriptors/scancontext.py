"""The Scan Context descriptor (Kim and Kim, IROS 2018), vectorised over points and clouds.

The ground plane around the sensor is split into ``num_rings`` rings of equal width up to
``max_range`` and ``num_sectors`` equal azimuth sectors. Each cell holds the maximum height of
its points (``z + sensor_height``, so that the ground is near zero); a cell without points is 0.
The matrix is returned flattened ring-major, so ``desc.reshape(num_rings, num_sectors)`` gives
rows = rings (near to far) and columns = sectors (counter-clockwise from the +x axis).

**Lateral variants.** A road driven the other way is usually driven in the other lane, a few
metres to the side, and the polar grid is sensitive to that shift (Scan Context++, Kim et al.,
T-RO 2021, augments the query for the same reason). With ``lateral_offsets``, each descriptor
also holds the matrices of the scan seen from those sideways offsets (along the sensor's y
axis), after the plain one; the distance compares every variant of the query with the plain
matrix of the map entry and keeps the smallest. On the tuning drives along KITTI 05 (seed 11)
and 08 (seed 21), offsets of +-2 m raised single-frame max F1 from 0.968 to 0.986 and from
0.848 to 0.933 (every third frame; docs/matching.md has the figures on unseen drives).
"""

from __future__ import annotations

import logging
from typing import ClassVar

import numpy as np
from pydantic import Field, field_validator

from seqlpd.core.component import Params
from seqlpd.core.descriptor import DescriptorExtractor

logger = logging.getLogger(__name__)


class ScanContextParams(Params):
    """Scan Context parameters; the defaults are the paper's."""

    num_rings: int = Field(20, ge=1, le=1000, description="rings (rows) from the sensor out")
    num_sectors: int = Field(60, ge=2, le=3600, description="azimuth sectors (columns)")
    max_range: float = Field(80.0, gt=0, description="outer radius of the last ring, metres")
    sensor_height: float = Field(2.0, description="added to z so the ground is near 0, metres")
    lateral_offsets: tuple[float, ...] = Field(
        (), max_length=8, description="sideways offsets (m, along the sensor's y axis) of "
        "extra matrices compared with the query; () = the plain Scan Context")

    @field_validator("lateral_offsets")
    @classmethod
    def _offsets(cls, v: tuple[float, ...]) -> tuple[float, ...]:
        for o in v:
            if not np.isfinite(o) or o == 0:
                raise ValueError(f"each lateral offset must be a finite, non-zero number of "
                                 f"metres (0 is the plain matrix, always kept), got {o}")
        if len(set(v)) != len(v):
            raise ValueError(f"lateral offsets must differ, got {list(v)}")
        return v


def scan_context_matrices(clouds: list[np.ndarray], num_rings: int, num_sectors: int,
                          max_range: float, sensor_height: float,
                          lateral_offsets: tuple[float, ...] = ()) -> np.ndarray:
    """``(B, V, num_rings, num_sectors)`` max-height matrices of ``clouds``, in one pass per
    view: ``V = 1 + len(lateral_offsets)``, the plain matrix and one per sideways offset (the
    scan as seen from that many metres along the sensor's y axis).

    Every point of every cloud is binned at once: its flat cell index is offset by the
    cloud's position in the batch, so a single ``maximum.at`` fills all matrices of a view.
    Points beyond ``max_range`` go to one spare slot that is dropped, which avoids copying
    masks. The coordinates are laid out once for all views.
    """
    cells = num_rings * num_sectors
    spare = len(clouds) * cells
    # 32-bit cell indices halve the memory the per-point arrays stream through
    index = np.int32 if spare < np.iinfo(np.int32).max else np.int64
    # One contiguous vector per coordinate (strided (N, 4) column reads are slow), in float32
    # like the sensor data: the output is float32 and float64 maths costs twice as much.
    x, y, z = (np.concatenate([np.asarray(c[:, k], dtype=np.float32) for c in clouds])
               for k in range(3))
    offset = np.repeat(np.arange(len(clouds), dtype=index) * cells, [len(c) for c in clouds])
    height = z + np.float32(sensor_height)
    ring_scale = np.float32(num_rings / max_range)
    sector_scale = np.float32(num_sectors / (2 * np.pi))
    views = []
    for lateral in (0.0, *lateral_offsets):
        yv = y - np.float32(lateral) if lateral else y
        r = np.hypot(x, yv)
        angle = np.arctan2(yv, x)
        angle *= sector_scale
        np.floor(angle, out=angle)
        # atan2 is in [-pi, pi]: negative angles wrap onto sectors S/2..S-1
        sector = angle.astype(index)
        sector[sector < 0] += num_sectors
        flat = (r * ring_scale).astype(index)
        flat *= num_sectors
        flat += sector
        flat += offset
        outside = r >= max_range
        flat[outside] = spare
        if outside.any():
            logger.debug("scan context: %d of %d points lie beyond max_range=%g m and are not "
                         "described", int(outside.sum()), outside.size, max_range)
        out = np.full(spare + 1, -np.inf, dtype=np.float32)
        np.maximum.at(out, flat, height)
        out = out[:-1]
        out[np.isneginf(out)] = 0.0  # the paper's convention for cells without points
        views.append(out.reshape(len(clouds), num_rings, num_sectors))
    return np.stack(views, axis=1)


class ScanContext(DescriptorExtractor[ScanContextParams]):
    """Scan Context: ring x sector matrix of maximum point heights (Kim and Kim, IROS 2018)."""

    name: ClassVar[str] = "scancontext"
    summary: ClassVar[str] = "Scan Context max-height polar grid (Kim & Kim, IROS 2018)"

    @property
    def variants(self) -> int:
        """Matrices per descriptor: the plain one and one per lateral offset."""
        return 1 + len(self.params.lateral_offsets)

    @property
    def dim(self) -> int:
        """``num_rings * num_sectors`` (1200 with the defaults) per matrix."""
        return self.params.num_rings * self.params.num_sectors * self.variants

    @property
    def shape(self) -> tuple[int, int]:
        """``(num_rings, num_sectors)``: how to reshape one matrix of a descriptor."""
        return self.params.num_rings, self.params.num_sectors

    def distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Scan Context's own distance, ``(M, dim) x (L, dim) -> (M, L)``: 1 minus the mean
        column cosine similarity at the best circular column shift, so sequence matchers
        (SeqSLAM) and the single-frame matcher rank by it instead of L2. With lateral
        variants, the smallest over the variants of each ``b`` (the queries) against the
        plain matrix of each ``a`` (the map entries)."""
        from seqlpd.matching.scancontext import _unit_columns, shift_distances

        r, s = self.shape
        plain = np.asarray(a, dtype=np.float32).reshape(len(a), self.variants, r, s)[:, 0]
        units, valid = _unit_columns(plain)
        queries = np.asarray(b, dtype=np.float32).reshape(len(b), self.variants, r, s)
        cols = [shift_distances(q, units, valid)[0] for q in queries]
        return np.stack(cols, axis=1) if cols else np.zeros((len(units), 0))

    def key(self, descriptors: np.ndarray) -> np.ndarray:
        """Ring keys (the mean of each ring of the plain matrix): invariant to the sensor's
        yaw, 20 floats, so the coarse step finds a revisit driven in either direction before
        the column-shift distance ranks it."""
        return ring_keys(self.plain(descriptors), self.params.num_rings)

    def plain(self, descriptors: np.ndarray) -> np.ndarray:
        """``(N, num_rings * num_sectors)``: the plain matrices, without lateral variants."""
        d = np.asarray(descriptors, dtype=np.float32)
        return d.reshape(len(d), self.variants, -1)[:, 0]

    def relative_yaw(self, query: np.ndarray, match: np.ndarray) -> float | None:
        """The yaw (radians) mapping the query scan into the match scan's frame, from the best
        column shift between the two plain matrices (a verifier's starting yaw)."""
        from seqlpd.matching.scancontext import scan_context_distance

        q, m = self.plain(np.atleast_2d(query))[0], self.plain(np.atleast_2d(match))[0]
        _, yaw_deg = scan_context_distance(q, m, self.params.num_rings)
        return float(-np.radians(yaw_deg))

    def _describe(self, clouds: list[np.ndarray]) -> np.ndarray:
        p = self.params
        mats = scan_context_matrices(clouds, p.num_rings, p.num_sectors, p.max_range,
                                     p.sensor_height, p.lateral_offsets)
        return mats.reshape(len(clouds), -1)


def ring_keys(descriptors: np.ndarray, num_rings: int) -> np.ndarray:
    """Rotation-invariant ring keys: the mean of each ring (row) of ``(N, R*S)`` descriptors."""
    d = np.asarray(descriptors, dtype=np.float32)
    return d.reshape(d.shape[0], num_rings, -1).mean(axis=2)
