"""Primitive shapes of the simulated world, stored column-wise as numpy arrays.

Three kinds cover everything the world needs: yaw-oriented vertical boxes (buildings, walls,
fences, car bodies), vertical cylinders (trunks, poles) and vertical-axis ellipsoids (tree
crowns, bushes). Every shape carries a reflectivity, a ``porosity`` (boxes: chance a ray passes
through a fence; ellipsoids: foliage density, see :mod:`seqlpd.sim.raycast`), a change
``group`` and an object id used to vary it between visits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: change groups: static shapes never change; the others depend on the visit index
STATIC, PARKED, VEGETATION, SHRUB = 0, 1, 2, 3

BOX_COLS = ("cx", "cy", "hx", "hy", "yaw", "z0", "z1", "refl", "porosity", "group", "oid")
CYL_COLS = ("cx", "cy", "r", "z0", "z1", "refl", "porosity", "group", "oid")
ELL_COLS = ("cx", "cy", "cz", "a", "b", "refl", "porosity", "group", "oid")


@dataclass
class ShapeTable:
    """A table of shapes of one kind: ``data`` is ``(N, len(cols))`` float64."""

    kind: str
    cols: tuple[str, ...]
    data: np.ndarray

    def __len__(self) -> int:
        return int(self.data.shape[0])

    def col(self, name: str) -> np.ndarray:
        """One column by name."""
        return self.data[:, self.cols.index(name)]

    def take(self, idx: np.ndarray) -> ShapeTable:
        """The rows ``idx`` as a new table."""
        return ShapeTable(self.kind, self.cols, self.data[idx])

    def radius(self) -> np.ndarray:
        """Horizontal bounding-circle radius of each shape, for culling."""
        if self.kind == "box":
            return np.hypot(self.col("hx"), self.col("hy"))
        if self.kind == "cyl":
            return self.col("r").copy()
        return self.col("a").copy()

    def zrange(self) -> tuple[np.ndarray, np.ndarray]:
        """Lowest and highest z of each shape."""
        if self.kind == "ell":
            return self.col("cz") - self.col("b"), self.col("cz") + self.col("b")
        return self.col("z0"), self.col("z1")


def empty_table(kind: str) -> ShapeTable:
    """An empty table of ``kind`` ('box', 'cyl' or 'ell')."""
    cols = {"box": BOX_COLS, "cyl": CYL_COLS, "ell": ELL_COLS}[kind]
    return ShapeTable(kind, cols, np.zeros((0, len(cols))))


class ShapeBuilder:
    """Collects shapes row by row while a world is built, then freezes them to tables."""

    def __init__(self) -> None:
        self._rows: dict[str, list[tuple[float, ...]]] = {"box": [], "cyl": [], "ell": []}
        self._next_oid = 0

    def new_oid(self) -> int:
        """A fresh object id; the parts of one object (car body and cabin) share it."""
        self._next_oid += 1
        return self._next_oid

    def box(self, cx: float, cy: float, hx: float, hy: float, yaw: float, z0: float, z1: float,
            refl: float, *, porosity: float = 0.0, group: int = STATIC, oid: int = 0) -> None:
        """Add a box of half sizes ``hx`` (along ``yaw``) and ``hy``, spanning z0..z1."""
        self._rows["box"].append((cx, cy, hx, hy, yaw, z0, z1, refl, porosity, group, oid))

    def cyl(self, cx: float, cy: float, r: float, z0: float, z1: float, refl: float, *,
            group: int = STATIC, oid: int = 0) -> None:
        """Add a vertical cylinder."""
        self._rows["cyl"].append((cx, cy, r, z0, z1, refl, 0.0, group, oid))

    def ell(self, cx: float, cy: float, cz: float, a: float, b: float, refl: float, *,
            density: float = 0.0, group: int = STATIC, oid: int = 0) -> None:
        """Add an ellipsoid with horizontal radius ``a`` and vertical radius ``b``.

        ``density`` > 0 makes it foliage: rays penetrate an exponential depth (mean 1/density m).
        """
        self._rows["ell"].append((cx, cy, cz, a, b, refl, density, group, oid))

    def tables(self) -> dict[str, ShapeTable]:
        """The collected shapes as one table per kind."""
        out = {}
        for kind, rows in self._rows.items():
            t = empty_table(kind)
            if rows:
                t = ShapeTable(kind, t.cols, np.asarray(rows, dtype=np.float64))
            out[kind] = t
        return out

