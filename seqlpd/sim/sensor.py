"""Spinning LiDAR models (VLP-16, HDL-64) and the scan of one frame."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from seqlpd.errors import ConfigError, available
from seqlpd.sim.raycast import cast_shapes
from seqlpd.sim.shapes import ShapeTable
from seqlpd.sim.terrain import Terrain


@dataclass(frozen=True)
class SensorModel:
    """Beam elevations (deg), azimuth columns per turn, range limits and error model."""

    name: str
    elevations_deg: tuple[float, ...]
    ncols: int
    max_range: float
    min_range: float = 0.9
    range_noise: float = 0.02
    dropout: float = 0.02
    spurious_per_scan: float = 8.0
    mount_height: float = 1.73

    @property
    def beams(self) -> int:
        """Number of lasers."""
        return len(self.elevations_deg)

    def elevations(self) -> np.ndarray:
        """Beam elevations in radians, sorted ascending (the ray layout of raycast)."""
        return np.radians(np.sort(np.asarray(self.elevations_deg, dtype=np.float64)))

    def directions(self) -> np.ndarray:
        """Unit ray directions in the sensor frame, ``(beams * ncols, 3)``, beam-major."""
        el = self.elevations()
        az = np.arange(self.ncols) * (2 * np.pi / self.ncols)
        ce, se = np.cos(el)[:, None], np.sin(el)[:, None]
        d = np.stack([ce * np.cos(az)[None], ce * np.sin(az)[None],
                      np.broadcast_to(se, (len(el), self.ncols))], axis=-1)
        return d.reshape(-1, 3)


def _hdl64_elevations() -> tuple[float, ...]:
    # upper block: +2 to -8.33 deg in 1/3 deg steps; lower block: -8.83 to -24.33 in 1/2 deg
    upper = 2.0 - np.arange(32) / 3.0
    lower = -8.83 - np.arange(32) * 0.5
    return tuple(float(round(v, 3)) for v in np.concatenate([upper, lower]))


SENSORS: dict[str, SensorModel] = {
    # 16 beams 2 deg apart over +/-15 deg, 0.2 deg azimuth steps (1800 columns), 100 m
    "vlp16": SensorModel("vlp16", tuple(float(v) for v in range(-15, 16, 2)), 1800, 100.0),
    # KITTI's HDL-64E at 10 Hz: about 0.18 deg azimuth, 120 m
    "hdl64": SensorModel("hdl64", _hdl64_elevations(), 2000, 120.0, min_range=2.5,
                         dropout=0.03, spurious_per_scan=20.0),
}


def get_sensor(name: str) -> SensorModel:
    """The sensor model called ``name``."""
    try:
        return SENSORS[name]
    except KeyError:
        raise ConfigError(f"unknown sensor {name!r}; {available(SENSORS)}", key="sensor") from None


def scan(sensor: SensorModel, pose: np.ndarray, terrain: Terrain, tables: list[ShapeTable],
         rng: np.random.Generator, dirs_sensor: np.ndarray | None = None) -> np.ndarray:
    """Simulate one sweep from sensor-to-world ``pose``: ``(N, 4)`` float32 x, y, z, intensity
    in the sensor frame. Misses (sky, beyond range) give no point."""
    d_s = sensor.directions() if dirs_sensor is None else dirs_sensor
    rot = pose[:3, :3]
    origin = pose[:3, 3].astype(np.float64)
    dirs = d_s @ rot.T
    yaw = float(np.arctan2(rot[1, 0], rot[0, 0]))
    tilt = float(np.arccos(np.clip(rot[2, 2], -1, 1))) + 0.01
    t_obj, inten = cast_shapes(tables, origin, dirs, yaw, tilt, sensor.elevations(), sensor.ncols,
                               rng)
    t_cap = np.minimum(t_obj, sensor.max_range)
    t_gnd = terrain.cast(origin, dirs, t_cap)
    ground = t_gnd < t_obj
    t = np.where(ground, t_gnd, t_obj)
    hit = np.flatnonzero(np.isfinite(t) & (t <= sensor.max_range) & (t >= sensor.min_range))
    gi = hit[ground[hit]]
    if len(gi):
        p = origin + dirs[gi] * t[gi, None]
        gx, gy = terrain.gradient(p[:, 0], p[:, 1], 0.5)
        nrm = np.stack([-gx, -gy, np.ones_like(gx)], 1)
        nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
        cosi = np.abs(np.sum(nrm * dirs[gi], axis=1))
        inten[gi] = terrain.reflectivity(p[:, 0], p[:, 1]) * cosi

    # error model: a few percent of returns dropped, more at grazing incidence
    th = t[hit]
    ih = inten[hit]
    p_drop = sensor.dropout + 0.3 * np.clip(0.05 - ih, 0, None) / 0.05
    keep = rng.random(len(hit)) >= p_drop
    hit, th, ih = hit[keep], th[keep], ih[keep]
    th = th + rng.normal(0.0, sensor.range_noise, len(th))
    ih = np.clip(ih * (1 + 0.1 * rng.standard_normal(len(ih))), 0, 1)

    # spurious returns (dust, multipath): random rays, at a random range short of the true one
    n_sp = int(rng.poisson(sensor.spurious_per_scan))
    if n_sp:
        sp_ray = rng.integers(0, len(d_s), n_sp)
        sp_t = rng.uniform(sensor.min_range, 30.0, n_sp)
        hit = np.concatenate([hit, sp_ray])
        th = np.concatenate([th, sp_t])
        ih = np.concatenate([ih, rng.uniform(0, 0.05, n_sp)])
    order = np.argsort(hit, kind="stable")
    hit, th, ih = hit[order], th[order], ih[order]
    pts = d_s[hit] * th[:, None]
    return np.concatenate([pts, ih[:, None]], axis=1).astype(np.float32)
