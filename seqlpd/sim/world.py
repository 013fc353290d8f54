"""The simulated world: terrain, static and changing shapes, and moving traffic.

What a frame sees depends on its *visit index* (how many times the drive has been here
before): parked cars come and go, shrubs appear and vanish and tree crowns grow or are
trimmed, all decided by a hash of (seed, object, visit) so any frame can be rendered alone,
in any order, with the same result.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from seqlpd.sim.populate import add_car
from seqlpd.sim.shapes import PARKED, SHRUB, VEGETATION, ShapeBuilder, ShapeTable
from seqlpd.sim.terrain import Terrain, densify

_MASK64 = (1 << 64) - 1


def unit_hash(seed: int, ids: np.ndarray, salt: int) -> np.ndarray:
    """Deterministic uniform numbers in [0, 1) from integer ids (splitmix64)."""
    with np.errstate(over="ignore"):
        x = (ids.astype(np.uint64) * np.uint64(0x9E3779B97F4A7C15)
             + np.uint64((seed * 1_000_003 + salt * 7919) & _MASK64))
        x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        x = x ^ (x >> np.uint64(31))
    return (x >> np.uint64(11)).astype(np.float64) / float(1 << 53)


@dataclass
class Traffic:
    """Cars driving along the ego route (looping around it), in both directions.

    Positions depend on time only, so a revisit meets different cars than the first pass.
    """

    centre: np.ndarray
    s0: np.ndarray
    speed: np.ndarray
    direction: np.ndarray
    offset: np.ndarray
    refl: np.ndarray
    _s: np.ndarray = field(init=False, repr=False)
    _tan: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self._s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(self.centre, axis=0).T))])
        tan = np.gradient(self.centre, axis=0)
        self._tan = tan / (np.linalg.norm(tan, axis=1, keepdims=True) + 1e-12)

    @classmethod
    def along(cls, centre: np.ndarray, rng: np.random.Generator, same: tuple[float, ...],
              oncoming: tuple[float, ...], per_km: float = 25.0) -> Traffic:
        """Random traffic on ``centre``, in lanes at lateral offsets ``same``/``oncoming``."""
        centre = densify(centre, 1.0)
        length = float(np.sum(np.hypot(*np.diff(centre, axis=0).T)))
        n = max(4, int(per_km * length / 1000))
        direction = np.where(rng.random(n) < 0.5, 1.0, -1.0)
        offset = np.where(direction > 0, rng.choice(same, n), rng.choice(oncoming, n))
        return cls(centre, rng.uniform(0, length, n), rng.uniform(5, 12, n), direction,
                   offset.astype(float), rng.uniform(0.3, 0.8, n))

    def shapes(self, t: float, ego_xy: np.ndarray, radius: float,
               terrain: Terrain) -> ShapeTable:
        """Boxes of the cars within ``radius`` of the ego at time ``t`` (none within 7 m)."""
        length = self._s[-1]
        s = np.mod(self.s0 + self.direction * self.speed * t, length)
        tx = np.interp(s, self._s, self._tan[:, 0])
        ty = np.interp(s, self._s, self._tan[:, 1])
        px = np.interp(s, self._s, self.centre[:, 0]) - ty * self.offset
        py = np.interp(s, self._s, self.centre[:, 1]) + tx * self.offset
        d = np.hypot(px - ego_xy[0], py - ego_xy[1])
        builder = ShapeBuilder()
        for k in np.flatnonzero((d < radius) & (d > 7.0)):
            yaw = float(np.arctan2(ty[k], tx[k]) + (np.pi if self.direction[k] < 0 else 0.0))
            add_car(builder, terrain, np.array([px[k], py[k]]), yaw, float(self.refl[k]),
                    group=0, oid=0)
        return builder.tables()["box"]


@dataclass
class World:
    """Terrain plus shape tables, with a KD-tree per table for range culling."""

    seed: int
    terrain: Terrain
    tables: dict[str, ShapeTable]
    counts: dict[str, int]
    parked_presence: float = 0.6
    _trees: dict[str, cKDTree] = field(init=False, repr=False)
    _rmax: dict[str, float] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self._trees = {}
        self._rmax = {}
        for kind, t in self.tables.items():
            if len(t):
                self._trees[kind] = cKDTree(np.stack([t.col("cx"), t.col("cy")], 1))
                self._rmax[kind] = float(t.radius().max())

    def shapes_near(self, xy: np.ndarray, radius: float, visit: int) -> list[ShapeTable]:
        """The shapes within ``radius`` (m, horizontally) as they are on visit ``visit``."""
        out = []
        for kind, tree in self._trees.items():
            idx = np.asarray(tree.query_ball_point(xy, radius + self._rmax[kind]), dtype=np.int64)
            if len(idx) == 0:
                continue
            sub = self.tables[kind].take(np.sort(idx))
            out.append(self._as_on_visit(sub, visit))
        return out

    def _as_on_visit(self, t: ShapeTable, visit: int) -> ShapeTable:
        group = t.col("group")
        if not np.any(group > 0):
            return t
        oid = t.col("oid").astype(np.int64)
        u = unit_hash(self.seed, oid, 2 * visit + 1)
        keep = np.ones(len(t), dtype=bool)
        keep[group == PARKED] = u[group == PARKED] < self.parked_presence
        shrub = group == SHRUB
        keep[shrub] = u[shrub] < 0.75
        out = t.take(np.flatnonzero(keep))
        if out.kind == "ell":
            veg_k = out.col("group") == VEGETATION
            if np.any(veg_k):
                scale = 0.8 + 0.35 * unit_hash(self.seed, out.col("oid").astype(np.int64),
                                               2 * visit + 2)
                data = out.data.copy()
                for name in ("a", "b"):
                    j = out.cols.index(name)
                    data[veg_k, j] *= scale[veg_k]
                out = ShapeTable(out.kind, out.cols, data)
        return out
