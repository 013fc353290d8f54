"""Lining roads with buildings, trees, poles, fences, walls and parked cars.

Each side of a road is cut into stretches of about 80 m, each with a zone type (urban,
suburban, industrial, park) that sets what appears there. A fraction of stretches copy one of
a few fixed facade templates, so that distant streets look alike. Nothing is placed on the
carriageway (checked against the road-distance raster, so this also holds where a real
trajectory passes twice) or on top of something already placed (an occupancy raster).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from seqlpd.sim.shapes import PARKED, SHRUB, VEGETATION, ShapeBuilder
from seqlpd.sim.terrain import Terrain, densify

ZONES = ("urban", "suburban", "industrial", "park")
ZONE_P = (0.35, 0.3, 0.15, 0.2)
STRETCH = 80.0


@dataclass(frozen=True)
class Layout:
    """Cross-section of a road: half width of the paved part and where cars park."""

    half_width: float
    parked_offset: float
    end_clearance: float = 12.0


class Occupancy:
    """A 1 m boolean raster of ground already claimed by an object footprint."""

    def __init__(self, terrain: Terrain) -> None:
        self.x0, self.y0 = terrain.x0, terrain.y0
        ny, nx = terrain.h.shape
        self.res = 1.0
        self.grid = np.zeros((int(ny * terrain.res) + 1, int(nx * terrain.res) + 1), dtype=bool)

    def _cells(self, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        i = np.clip(((pts[:, 0] - self.x0) / self.res).astype(int), 0, self.grid.shape[1] - 1)
        j = np.clip(((pts[:, 1] - self.y0) / self.res).astype(int), 0, self.grid.shape[0] - 1)
        return j, i

    def free(self, pts: np.ndarray) -> bool:
        """True when none of the sample points falls on a claimed cell."""
        return not bool(self.grid[self._cells(pts)].any())

    def claim(self, pts: np.ndarray) -> None:
        """Claim the cells under the sample points."""
        self.grid[self._cells(pts)] = True


def footprint(cx: float, cy: float, yaw: float, hx: float, hy: float) -> np.ndarray:
    """Sample points covering a rotated rectangle (about 1 m apart, at most 13 x 13)."""
    nu = int(min(max(np.ceil(2 * hx), 2), 13))
    nv = int(min(max(np.ceil(2 * hy), 2), 13))
    u, v = np.meshgrid(np.linspace(-hx, hx, nu), np.linspace(-hy, hy, nv))
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([cx + c * u.ravel() - s * v.ravel(), cy + s * u.ravel() + c * v.ravel()], 1)


class Populator:
    """Places objects along road centrelines into a :class:`ShapeBuilder`."""

    def __init__(self, rng: np.random.Generator, terrain: Terrain, layout: Layout,
                 shapes: ShapeBuilder, template_fraction: float = 0.25, n_templates: int = 2):
        self.rng = rng
        self.terrain = terrain
        self.layout = layout
        self.shapes = shapes
        self.occ = Occupancy(terrain)
        self.template_fraction = template_fraction
        self.templates = [self._make_template() for _ in range(n_templates)]
        self.counts: dict[str, int] = {}

    def _count(self, what: str) -> None:
        self.counts[what] = self.counts.get(what, 0) + 1

    def _make_template(self) -> list[tuple[float, float, float, float, float]]:
        """A facade: buildings as (start s, width, depth, height, setback) over one stretch."""
        out: list[tuple[float, float, float, float, float]] = []
        s = 0.0
        while True:
            w = float(self.rng.uniform(10, 22))
            if s + w > STRETCH:
                return out
            out.append((s, w, float(self.rng.uniform(10, 18)), float(self.rng.uniform(8, 16)),
                        float(self.rng.uniform(1.5, 3.0))))
            s += w + float(self.rng.uniform(2, 5))

    # -- placing single objects ------------------------------------------------------------
    def _ok(self, pts: np.ndarray, clearance: float) -> bool:
        dist = self.terrain.distance_to_road(pts[:, 0], pts[:, 1])
        return bool(np.all(dist >= clearance)) and self.occ.free(pts)

    def building(self, p: np.ndarray, yaw: float, w: float, d: float, h: float) -> bool:
        """A box building whose road-facing side is centred at ``p`` (depth away from road)."""
        pts = footprint(p[0], p[1], yaw, w / 2, d / 2)
        if not self._ok(pts, self.layout.half_width + 2.0):
            return False
        self.occ.claim(pts)
        g = self.terrain.height(pts[:, 0], pts[:, 1])
        refl = float(self.rng.uniform(0.25, 0.6))
        self.shapes.box(p[0], p[1], w / 2, d / 2, yaw, float(g.min()) - 0.5, float(g.max()) + h,
                        refl, oid=self.shapes.new_oid())
        self._count("building")
        return True

    def tree(self, p: np.ndarray, *, changing: bool = False) -> bool:
        """Trunk cylinder plus a foliage ellipsoid crown."""
        if not self._ok(p[None], self.layout.half_width + 0.8):
            return False
        self.occ.claim(p[None])
        g = float(self.terrain.height(p[:1], p[1:2])[0])
        trunk = float(self.rng.uniform(1.8, 3.5))
        a = float(self.rng.uniform(1.5, 3.5))
        b = float(self.rng.uniform(1.5, 3.0))
        oid = self.shapes.new_oid()
        group = VEGETATION if changing else 0
        self.shapes.cyl(p[0], p[1], float(self.rng.uniform(0.12, 0.3)), g - 0.2, g + trunk + b,
                        0.3, oid=oid)
        self.shapes.ell(p[0], p[1], g + trunk + 0.8 * b, a, b, 0.25,
                        density=float(self.rng.uniform(0.8, 1.6)), group=group, oid=oid)
        self._count("tree")
        return True

    def bush(self, p: np.ndarray) -> None:
        """A low shrub that comes and goes between visits."""
        if not self._ok(p[None], self.layout.half_width + 1.0):
            return
        g = float(self.terrain.height(p[:1], p[1:2])[0])
        a = float(self.rng.uniform(0.6, 1.5))
        self.shapes.ell(p[0], p[1], g + 0.3 * a, a, 0.7 * a, 0.3, density=2.0, group=SHRUB,
                        oid=self.shapes.new_oid())
        self._count("bush")

    def pole(self, p: np.ndarray) -> None:
        """A street light or sign pole."""
        if not self._ok(p[None], self.layout.half_width + 0.5):
            return
        self.occ.claim(p[None])
        g = float(self.terrain.height(p[:1], p[1:2])[0])
        self.shapes.cyl(p[0], p[1], float(self.rng.uniform(0.08, 0.18)), g - 0.2,
                        g + float(self.rng.uniform(5, 9)), 0.55, oid=self.shapes.new_oid())
        self._count("pole")

    def barrier(self, p: np.ndarray, yaw: float, length: float, *, wall: bool) -> None:
        """A solid wall or a see-through fence along the road."""
        pts = footprint(p[0], p[1], yaw, length / 2, 0.15)
        if not self._ok(pts, self.layout.half_width + 0.5):
            return
        self.occ.claim(pts)
        g = self.terrain.height(pts[:, 0], pts[:, 1])
        height = float(self.rng.uniform(1.8, 3.0)) if wall else float(self.rng.uniform(1.0, 1.8))
        self.shapes.box(p[0], p[1], length / 2, 0.12 if wall else 0.05, yaw, float(g.min()) - 0.3,
                        float(g.max()) + height, 0.4 if wall else 0.5,
                        porosity=0.0 if wall else 0.55, oid=self.shapes.new_oid())
        self._count("wall" if wall else "fence")

    def parked_car(self, p: np.ndarray, yaw: float) -> None:
        """A parked car (body and cabin); whether it is there depends on the visit."""
        pts = footprint(p[0], p[1], yaw, 2.3, 1.0)
        if not self._ok(pts, self.layout.parked_offset - 1.4):
            return
        self.occ.claim(pts)
        add_car(self.shapes, self.terrain, p, yaw, float(self.rng.uniform(0.3, 0.8)),
                group=PARKED, oid=self.shapes.new_oid())
        self._count("parked_car")

    # -- along a road ----------------------------------------------------------------------
    def road(self, line: np.ndarray, *, skip_ends: bool = True) -> None:
        """Line both sides of the road centreline ``line`` (n, 2) with objects."""
        pts = densify(line, 1.0)
        if len(pts) < 3:
            return
        tan = np.gradient(pts, axis=0)
        tan /= np.linalg.norm(tan, axis=1, keepdims=True) + 1e-12
        nrm = np.stack([-tan[:, 1], tan[:, 0]], 1)
        n = len(pts)
        lo = int(self.layout.end_clearance) if skip_ends else 0
        hi = n - lo
        for side in (1.0, -1.0):
            for start in range(lo, hi, int(STRETCH)):
                stop = min(start + int(STRETCH), hi)
                self._stretch(pts, tan, nrm, side, start, stop)

    def _frame(self, pts: np.ndarray, tan: np.ndarray, nrm: np.ndarray, side: float, k: int,
               lateral: float) -> tuple[np.ndarray, float]:
        k = int(np.clip(k, 0, len(pts) - 1))
        p = pts[k] + side * nrm[k] * lateral
        return p, float(np.arctan2(tan[k, 1], tan[k, 0]))

    def _stretch(self, pts: np.ndarray, tan: np.ndarray, nrm: np.ndarray, side: float,
                 start: int, stop: int) -> None:
        rng = self.rng
        hw = self.layout.half_width
        zone = ZONES[int(rng.choice(len(ZONES), p=ZONE_P))]
        if rng.random() < self.template_fraction:
            tpl = self.templates[int(rng.integers(len(self.templates)))]
            for s0, w, d, h, setback in tpl:
                kt = start + int(s0 + w / 2)
                if kt >= stop:
                    break
                p, yaw = self._frame(pts, tan, nrm, side, kt, hw + 3.0 + setback + d / 2)
                self.building(p, yaw, w, d, h)
            for kp in range(start + 5, stop, 20):
                self.pole(self._frame(pts, tan, nrm, side, kp, hw + 1.0)[0])
            self._count("template_stretch")
            return
        k = float(start)
        while k < stop:  # the building row
            if zone == "park":
                p, _ = self._frame(pts, tan, nrm, side, int(k), hw + rng.uniform(3, 25))
                self.tree(p, changing=rng.random() < 0.3)
                if rng.random() < 0.5:
                    self.bush(self._frame(pts, tan, nrm, side, int(k) + 3,
                                          hw + rng.uniform(2, 10))[0])
                k += rng.uniform(5, 12)
                continue
            if zone == "urban":
                w, d, h, setback, gap = (rng.uniform(10, 30), rng.uniform(10, 25),
                                         rng.uniform(8, 28), rng.uniform(0.5, 4), rng.uniform(0, 5))
            elif zone == "suburban":
                w, d, h, setback, gap = (rng.uniform(8, 14), rng.uniform(8, 12),
                                         rng.uniform(4, 8), rng.uniform(4, 10), rng.uniform(5, 15))
            else:
                w, d, h, setback, gap = (rng.uniform(25, 60), rng.uniform(20, 40),
                                         rng.uniform(6, 12), rng.uniform(5, 15), rng.uniform(5, 20))
            kc = int(k + w / 2)
            if kc < stop:
                p, yaw = self._frame(pts, tan, nrm, side, kc, hw + 3.0 + setback + d / 2)
                self.building(p, yaw, w, d, h)
                if zone == "suburban" and rng.random() < 0.6:
                    p, yaw = self._frame(pts, tan, nrm, side, kc, hw + 3.3)
                    self.barrier(p, yaw, w, wall=False)
                    self.tree(self._frame(pts, tan, nrm, side, kc, hw + 3.0 + setback / 2)[0],
                              changing=True)
                if zone == "industrial" and rng.random() < 0.5:
                    p, yaw = self._frame(pts, tan, nrm, side, kc, hw + 3.5)
                    self.barrier(p, yaw, w + gap, wall=True)
            k += w + gap
        # street furniture between the kerb and the buildings
        for kf in np.arange(start + rng.uniform(0, 10), stop, rng.uniform(25, 35)):
            self.pole(self._frame(pts, tan, nrm, side, int(kf), hw + 1.0)[0])
        if zone in ("urban", "suburban") and rng.random() < 0.6:
            for kf in np.arange(start + rng.uniform(0, 6), stop, rng.uniform(8, 14)):
                self.tree(self._frame(pts, tan, nrm, side, int(kf), hw + 2.0)[0])
        if zone != "park":
            kk = start + float(rng.uniform(0, 5))
            while kk < stop:
                if rng.random() < 0.55:
                    p, yaw = self._frame(pts, tan, nrm, side, int(kk), self.layout.parked_offset)
                    self.parked_car(p, yaw)
                kk += rng.uniform(5.5, 8.0)


def add_car(shapes: ShapeBuilder, terrain: Terrain, p: np.ndarray, yaw: float, refl: float, *,
            group: int, oid: int) -> None:
    """A car as a body box and a glassy cabin box, standing on the terrain at ``p``."""
    g = float(terrain.height(p[:1], p[1:2])[0])
    shapes.box(p[0], p[1], 2.25, 0.9, yaw, g + 0.3, g + 1.0, refl, group=group, oid=oid)
    back = -0.3
    cx, cy = p[0] + back * np.cos(yaw), p[1] + back * np.sin(yaw)
    shapes.box(cx, cy, 1.25, 0.8, yaw, g + 1.0, g + 1.5, 0.08, group=group, oid=oid)
