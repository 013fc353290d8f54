"""The ground: a height raster with roads, curbs and slopes, and ray marching against it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

#: reflectivity of asphalt, pavement and grass/soil
REFL_ROAD, REFL_SIDEWALK, REFL_GRASS = 0.12, 0.25, 0.35


@dataclass
class Terrain:
    """Ground heights ``h[j, i]`` at ``(x0 + i*res, y0 + j*res)`` and distance to the nearest road
    centreline ``road_dist`` on the same grid, used for materials, curbs and placement."""

    x0: float
    y0: float
    res: float
    h: np.ndarray
    road_dist: np.ndarray
    road_half_width: float

    def _bilinear(self, grid: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        ny, nx = grid.shape
        fx = np.clip((x - self.x0) / self.res, 0, nx - 1.001)
        fy = np.clip((y - self.y0) / self.res, 0, ny - 1.001)
        i = fx.astype(np.int64)
        j = fy.astype(np.int64)
        ax, ay = fx - i, fy - j
        flat = grid.ravel()
        k = j * nx + i
        top = flat[k] * (1 - ax) + flat[k + 1] * ax
        bot = flat[k + nx] * (1 - ax) + flat[k + nx + 1] * ax
        return top * (1 - ay) + bot * ay

    def height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Ground height at world points (bilinear; clamped at the raster border)."""
        return self._bilinear(self.h, np.asarray(x, float), np.asarray(y, float))

    def distance_to_road(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Distance (m) from world points to the nearest road centreline."""
        return self._bilinear(self.road_dist, np.asarray(x, float), np.asarray(y, float))

    def reflectivity(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Ground material reflectivity: asphalt on roads, pavement beside, then grass."""
        dist = self.distance_to_road(x, y)
        hw = self.road_half_width
        return np.where(dist < hw, REFL_ROAD, np.where(dist < hw + 3.0, REFL_SIDEWALK, REFL_GRASS))

    def gradient(self, x: np.ndarray, y: np.ndarray, step: float = 1.0) -> tuple[np.ndarray,
                                                                                 np.ndarray]:
        """dh/dx and dh/dy by central differences over ``step`` metres."""
        gx = (self.height(x + step, y) - self.height(x - step, y)) / (2 * step)
        gy = (self.height(x, y + step) - self.height(x, y - step)) / (2 * step)
        return gx, gy

    def cast(self, origin: np.ndarray, dirs: np.ndarray, t_max: np.ndarray,
             max_slope: float = 0.25) -> np.ndarray:
        """Distance along each ray to the ground, or inf when it is not reached before ``t_max``.

        Rays are marched at geometrically growing steps (the ground is smooth at that scale)
        and the first sign change is refined by regula falsi. Rays climbing faster than
        ``max_slope`` can never meet the ground and are skipped.
        """
        m = dirs.shape[0]
        out = np.full(m, np.inf)
        cand = np.flatnonzero(dirs[:, 2] < max_slope)
        if len(cand) == 0:
            return out
        # fast path: treat the ground as the tangent plane under the sensor, then correct by
        # fixed-point steps against the real heights; most downward rays converge in 3 steps
        ox, oy = np.array([origin[0]]), np.array([origin[1]])
        h0 = float(self.height(ox, oy)[0])
        gx, gy = (float(v[0]) for v in self.gradient(ox, oy, 3.0))
        d = dirs[cand]
        den = gx * d[:, 0] + gy * d[:, 1] - d[:, 2]
        plane = den > 0.02
        t = np.where(plane, (origin[2] - h0) / np.maximum(den, 0.02), np.inf)
        sel = np.flatnonzero(plane & (t < t_max[cand] * 1.5))
        tt, dd, dn = t[sel], d[sel], den[sel]
        f = np.zeros(len(sel))
        for _ in range(4):
            f = origin[2] + tt * dd[:, 2] - self.height(origin[0] + tt * dd[:, 0],
                                                        origin[1] + tt * dd[:, 1])
            tt = tt + f / dn
        ok = (np.abs(f) < 0.01) & (tt > 0)
        done = sel[ok]
        out[cand[done]] = np.where(tt[ok] <= t_max[cand[done]], tt[ok], np.inf)
        rest = np.ones(len(cand), dtype=bool)
        rest[done] = False
        cand = cand[rest]
        if len(cand) == 0:
            return out
        self._march(origin, dirs, cand, t_max, out)
        return out

    def _march(self, origin: np.ndarray, dirs: np.ndarray, cand: np.ndarray,
               t_max: np.ndarray, out: np.ndarray) -> None:
        """Geometric-step marching plus regula falsi for the rays the fast path left."""
        d = dirs[cand]
        tm = t_max[cand].copy()
        # a climbing ray is out of reach once it is above the highest ground around
        reach = float(np.max(tm[np.isfinite(tm)], initial=0.0)) + 1.0
        ny, nx = self.h.shape
        i0, i1 = (int(np.clip((origin[0] + k * reach - self.x0) / self.res, 0, nx))
                  for k in (-1, 1))
        j0, j1 = (int(np.clip((origin[1] + k * reach - self.y0) / self.res, 0, ny))
                  for k in (-1, 1))
        hmax = float(self.h[j0:j1 + 1, i0:i1 + 1].max()) if i1 > i0 and j1 > j0 else np.inf
        up = d[:, 2] > 1e-6
        tm[up] = np.minimum(tm[up], (hmax - origin[2]) / d[up, 2])
        keep = tm > 0
        cand, d, tm = cand[keep], d[keep], tm[keep]
        ts = 0.3 * np.power(1.3, np.arange(24))  # 0.3 m .. ~125 m
        prev_t = np.zeros(len(cand))
        prev_f = origin[2] - self.height(np.full(len(cand), origin[0]),
                                         np.full(len(cand), origin[1]))
        found_lo = np.full(len(cand), np.nan)
        found_hi = np.full(len(cand), np.nan)
        flo = np.zeros(len(cand))
        fhi = np.zeros(len(cand))
        active = np.arange(len(cand))
        for t in ts:
            if len(active) == 0:
                break
            da = d[active]
            f = origin[2] + t * da[:, 2] - self.height(origin[0] + t * da[:, 0],
                                                       origin[1] + t * da[:, 1])
            crossed = f <= 0
            idx = active[crossed]
            found_lo[idx] = prev_t[active[crossed]]
            found_hi[idx] = t
            flo[idx] = prev_f[active[crossed]]
            fhi[idx] = f[crossed]
            prev_t[active] = t
            prev_f[active] = f
            still = ~crossed & (t < tm[active])
            active = active[still]
        hit = np.flatnonzero(np.isfinite(found_hi))
        lo, hi = found_lo[hit], found_hi[hit]
        f_lo, f_hi = flo[hit], fhi[hit]
        dh = d[hit]
        for _ in range(3):
            tt = lo + (hi - lo) * f_lo / np.maximum(f_lo - f_hi, 1e-12)
            f = origin[2] + tt * dh[:, 2] - self.height(origin[0] + tt * dh[:, 0],
                                                        origin[1] + tt * dh[:, 1])
            above = f > 0
            lo = np.where(above, tt, lo)
            f_lo = np.where(above, f, f_lo)
            hi = np.where(above, hi, tt)
            f_hi = np.where(above, f_hi, f)
        tt = lo + (hi - lo) * f_lo / np.maximum(f_lo - f_hi, 1e-12)
        out[cand[hit]] = np.where(tt <= tm[hit], tt, np.inf)


def rasterise_roads(polylines: list[np.ndarray], x0: float, y0: float, res: float,
                    shape: tuple[int, int]) -> np.ndarray:
    """Distance (m) from every cell to the nearest road centreline sample."""
    mask = np.ones(shape, dtype=bool)
    for line in polylines:
        pts = densify(line, res * 0.5)
        i = np.clip(np.round((pts[:, 0] - x0) / res).astype(int), 0, shape[1] - 1)
        j = np.clip(np.round((pts[:, 1] - y0) / res).astype(int), 0, shape[0] - 1)
        mask[j, i] = False
    return (ndimage.distance_transform_edt(mask) * res).astype(np.float32)


def densify(line: np.ndarray, step: float) -> np.ndarray:
    """Resample a polyline ``(n, k)`` at about ``step`` spacing along its xy length."""
    seg = np.hypot(*np.diff(line[:, :2], axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(int(np.ceil(s[-1] / step)) + 1, 2)
    ss = np.linspace(0, s[-1], n)
    return np.stack([np.interp(ss, s, line[:, k]) for k in range(line.shape[1])], axis=1)


def add_curbs(h: np.ndarray, road_dist: np.ndarray, half_width: float,
              curb: float = 0.15) -> np.ndarray:
    """Raise everything beyond the road edge by a curb height (a 0.3 m ramp, not a cliff)."""
    ramp = np.clip((road_dist - half_width) / 0.3, 0, 1)
    return (h + curb * ramp).astype(np.float32)


def path_heights(ground: np.ndarray, x0: float, y0: float, res: float, shape: tuple[int, int],
                 smooth_m: float = 6.0) -> np.ndarray:
    """A smooth height field that passes through the ground points ``ground`` (n, 3).

    Each cell takes the height of the nearest path sample, then a Gaussian blur removes the
    steps between Voronoi cells; on the path itself the field is locally linear, so the blur
    keeps it within centimetres of the given heights.
    """
    pts = densify(ground, res * 0.5)
    i = np.clip(np.round((pts[:, 0] - x0) / res).astype(int), 0, shape[1] - 1)
    j = np.clip(np.round((pts[:, 1] - y0) / res).astype(int), 0, shape[0] - 1)
    hsum = np.zeros(shape)
    cnt = np.zeros(shape)
    np.add.at(hsum, (j, i), pts[:, 2])
    np.add.at(cnt, (j, i), 1)
    have = cnt > 0
    base = np.where(have, hsum / np.maximum(cnt, 1), 0.0)
    _, (nj, ni) = ndimage.distance_transform_edt(~have, return_indices=True)
    filled = base[nj, ni]
    return ndimage.gaussian_filter(filled, smooth_m / res, mode="nearest").astype(np.float32)
