"""Place sets for training and evaluation: submaps with positions, run and world ids.

Two sources:

``toy``
    Procedural worlds made here (boxes and poles beside a winding road, surfaces sampled
    directly, no ray casting): fast enough for tests and CPU smoke training.
``sim``
    Cached drives of :mod:`seqlpd.sim` (KITTI layout), read with the KITTI reader and cut
    into PointNetVLAD submaps or single scans prepared as the pipeline prepares them; each
    drive is split in time into runs.

Worlds are placed 100 km apart, so that places of different worlds are always negatives.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from seqlpd.data.submaps import normalise
from seqlpd.errors import DataError

logger = logging.getLogger(__name__)

WORLD_SPACING = 100_000.0
#: bump when the cached submaps would change
SUBMAP_CACHE_VERSION = 1
#: bump when the cached prepared scans would change
SCAN_CACHE_VERSION = 1


@dataclass
class PlaceSet:
    """``clouds`` ``(M, N, 3)`` float32 normalised submaps at ``positions`` ``(M, 2)``."""

    clouds: np.ndarray
    positions: np.ndarray
    run: np.ndarray
    world: np.ndarray

    def __len__(self) -> int:
        return len(self.clouds)

    def runs_of(self, world: int) -> list[np.ndarray]:
        """Indices of each run of ``world``, in run order."""
        sel = self.world == world
        return [np.flatnonzero(sel & (self.run == r)) for r in np.unique(self.run[sel])]


def _road(rng: np.random.Generator, length: float, step: float = 1.0) -> np.ndarray:
    heading = rng.uniform(0, 2 * np.pi)
    turn = np.cumsum(rng.normal(0, 0.04, int(length / step)))
    ang = heading + np.convolve(turn, np.ones(15) / 15, "same")
    return np.cumsum(np.stack([np.cos(ang), np.sin(ang)], 1) * step, axis=0)


def _surfaces(rng: np.random.Generator, road: np.ndarray, density: float) -> np.ndarray:
    """Points on the boxes and poles of one world, ``(P, 3)``."""
    pts = []
    n_obj = int(len(road) * density)
    anchor = road[rng.integers(0, len(road), n_obj)]
    side = rng.choice([-1, 1], n_obj) * rng.uniform(6, 25, n_obj)
    ang = rng.uniform(0, 2 * np.pi, n_obj)
    centres = anchor + np.stack([np.cos(ang), np.sin(ang)], 1) * side[:, None]
    # Keep the road itself free.
    centres = centres[cKDTree(road).query(centres)[0] > 4.0]
    for c in centres:
        if rng.random() < 0.5:   # a building: four walls and a roof
            w, d, h = rng.uniform(3, 15), rng.uniform(3, 15), rng.uniform(3, 12)
            yaw = rng.uniform(0, np.pi)
            m = int(w * d + 2 * (w + d) * h)
            u = rng.uniform(-0.5, 0.5, (m, 3)) * [w, d, h]
            face = rng.integers(0, 5, m)
            u[face == 0, 0], u[face == 1, 0] = -w / 2, w / 2
            u[face == 2, 1], u[face == 3, 1] = -d / 2, d / 2
            u[face == 4, 2] = h / 2
            u[:, 2] += h / 2
            r = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
            u[:, :2] = u[:, :2] @ r.T
        else:                    # a pole or tree trunk
            rad, h = rng.uniform(0.1, 1.0), rng.uniform(2, 9)
            m = int(40 * h)
            t = rng.uniform(0, 2 * np.pi, m)
            u = np.stack([rad * np.cos(t), rad * np.sin(t), rng.uniform(0, h, m)], 1)
        pts.append(u + np.array([c[0], c[1], 0.0]))
    return np.concatenate(pts)


def toy_places(seeds: list[int], *, runs: int = 2, places: int = 40, stride: float = 5.0,
               num_points: int = 1024, radius: float = 25.0, density: float = 0.6,
               noise: float = 0.05) -> PlaceSet:
    """Procedural worlds: ``runs`` drives of ``places`` submaps each, per world seed."""
    clouds, pos, run_id, world_id = [], [], [], []
    for w, seed in enumerate(seeds):
        rng = np.random.default_rng([seed, 7])
        road = _road(rng, places * stride + 2 * radius)
        surf = _surfaces(rng, road, density)
        tree = cKDTree(surf[:, :2])
        for r in range(runs):
            rr = np.random.default_rng([seed, 7, r + 1])
            keep = rr.random(len(surf)) > 0.1        # some change between runs
            start = rr.uniform(0, stride)
            for i in range(places):
                k = int(radius + start + i * stride)
                p = road[k] + rr.normal(0, 1.0, 2)
                head = np.arctan2(*(road[k + 1] - road[k - 1])[::-1]) + rr.normal(0, 0.1)
                idx = np.asarray(tree.query_ball_point(p, radius), dtype=np.int64)
                idx = idx[keep[idx]]
                if idx.size < 50:
                    raise DataError(f"toy world {seed}: only {idx.size} points near place {i}; "
                                    f"raise density")
                pick = rr.choice(idx, num_points, replace=idx.size < num_points)
                local = surf[pick] - np.array([p[0], p[1], 0.0])
                c, s = np.cos(-head), np.sin(-head)
                local[:, :2] = local[:, :2] @ np.array([[c, -s], [s, c]]).T
                local += rr.normal(0, noise, local.shape)
                clouds.append(normalise(local))
                pos.append(p + np.array([w * WORLD_SPACING, 0.0]))
                run_id.append(r)
                world_id.append(w)
    return PlaceSet(np.stack(clouds).astype(np.float32), np.asarray(pos), np.asarray(run_id),
                    np.asarray(world_id))


def sim_places(seeds: list[int], *, runs: int = 2, frames: int = 300, num_points: int = 4096,
               route: str = "procedural", sensors: Sequence[str] = ("vlp16",),
               stride: float = 10.0, unit: str = "submap",
               trajectories: Sequence[tuple[int, str, Sequence[str] | None]] = ()
               ) -> PlaceSet:
    """Drives of :mod:`seqlpd.sim` (cached), cut into places every ``stride`` metres.

    ``unit`` ``submap``: PointNetVLAD submaps (20 m, ground removed, ``num_points`` points,
    normalised). ``scan``: single raw scans prepared as a learned descriptor prepares them
    at run time (:func:`seqlpd.data.submaps.scan_cloud`: ground removed, resampled with seed
    0, in metres), so a network trains on what the pipeline feeds it.

    One world per seed on ``route``, then one per ``(seed, trajectory file, sensors)`` in
    ``trajectories`` (the simulator along a KITTI trajectory); each world is driven once
    with each of ``sensors`` (a trajectory's own, unless None). The drives of one world share
    its place frame, so a scan of one sensor is a positive of the other sensor's scans of the
    same place, never a negative. Each drive's frames are split
    in time into ``runs`` equal parts, so that run ``r`` revisits what earlier runs saw
    wherever the route loops back. The places of each drive are cached beside it
    (``submaps-*.npz``, ``scans-*.npz``), because cutting them (one RANSAC ground fit per
    scan) costs more than a short training run's data loading should.
    """
    from seqlpd.sim import cached_sequence

    if unit not in ("submap", "scan"):
        raise DataError(f"unknown place unit {unit!r}; expected 'submap' or 'scan'")
    if not sensors:
        raise DataError("sensors is empty; name at least one of 'vlp16', 'hdl64'")
    # route "demo" as the sim dataset passes it by default, so that a drive along a
    # trajectory shares its cache with `dataset: {type: sim, params: {trajectory: ...}}`.
    worlds: list[tuple[dict[str, Any], Sequence[str]]] = [
        ({"seed": s, "route": route}, sensors) for s in seeds]
    worlds += [({"seed": s, "route": "demo", "trajectory": t}, own or sensors)
               for s, t, own in trajectories]
    drives = [(cached_sequence(frames=frames, sensor=sensor, **world), int(world["seed"]), w)
              for w, (world, drivers) in enumerate(worlds) for sensor in drivers]
    cut = _drive_submaps if unit == "submap" else _drive_scans
    clouds, pos, run_id, world_id = [], [], [], []
    for path, seed, w in drives:
        pts, xy, centre, n_frames = cut(path, num_points, stride, seed)
        clouds.append(pts)
        pos.append(xy + np.array([w * WORLD_SPACING, 0.0]))
        run_id.append(np.minimum(centre * runs // n_frames, runs - 1))
        world_id.append(np.full(len(xy), w))
    if sum(len(c) for c in clouds) == 0:
        raise DataError(f"simulated worlds {[p.name for p, _, _ in drives]} gave no places; "
                        f"simulate more frames")
    return PlaceSet(np.concatenate(clouds).astype(np.float32), np.concatenate(pos),
                    np.concatenate(run_id), np.concatenate(world_id))


Places = tuple[np.ndarray, np.ndarray, np.ndarray, int]


def _cached(cache: Path, make: Callable[[], Places]) -> Places:
    """``(clouds, xy, centre frames, frame count)`` from ``cache``, else built and saved."""
    if cache.is_file():
        z = np.load(cache)
        return z["clouds"], z["xy"], z["centre"], int(z["n_frames"])
    clouds, xy, centre, n_frames = make()
    tmp = cache.with_name(cache.name + ".tmp.npz")
    np.savez(tmp, clouds=clouds, xy=xy, centre=centre, n_frames=n_frames)
    os.replace(tmp, cache)   # atomic: a concurrent reader never sees half a file
    logger.info("cut %d places of %s into %s", len(clouds), cache.parent.name, cache.name)
    return clouds, xy, centre, n_frames


def _drive_scans(path: Path, num_points: int, stride: float, seed: int) -> Places:
    """One prepared scan every ``stride`` metres (``seed`` is unused: every scan is
    resampled with seed 0, as the pipeline's descriptors do by default)."""
    cache = path / f"scans-n{num_points}-s{stride:g}-v{SCAN_CACHE_VERSION}.npz"
    return _cached(cache, lambda: _prepare_scans(path, num_points, stride))


def _prepare_scans(path: Path, num_points: int, stride: float) -> Places:
    from seqlpd.data.kitti import KittiOdometry
    from seqlpd.data.submaps import scan_cloud

    ds = KittiOdometry(path=str(path))
    poses = ds.poses
    if poses is None:
        raise DataError(f"{path}: a scan training set needs the drive's poses")
    step = np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1)
    travelled = np.r_[0.0, np.cumsum(step)]
    picks, next_at = [], 0.0
    for i, t in enumerate(travelled):
        if t + 1e-9 >= next_at:
            picks.append(i)
            next_at = t + stride
    clouds = np.stack([scan_cloud(ds[i].points, num_points, ground=True, seed=0)
                       for i in picks]).astype(np.float32)
    return clouds, poses[picks, :2, 3], np.asarray(picks, dtype=np.int64), len(ds)


def _drive_submaps(path: Path, num_points: int, stride: float, seed: int) -> Places:
    """PointNetVLAD submaps of one drive, from its cache if built."""
    cache = path / f"submaps-n{num_points}-s{stride:g}-seed{seed}-v{SUBMAP_CACHE_VERSION}.npz"
    return _cached(cache, lambda: _cut_submaps(path, num_points, stride, seed))


def _cut_submaps(path: Path, num_points: int, stride: float, seed: int) -> Places:
    from seqlpd.data.kitti import KittiOdometry
    from seqlpd.data.submaps import pointnetvlad_submaps

    ds = KittiOdometry(path=str(path))
    subs = list(pointnetvlad_submaps(ds, n_points=num_points, stride=stride, seed=seed))
    if not subs:
        raise DataError(f"{path}: no submaps (drive shorter than one 20 m submap)")
    clouds = np.stack([s.points for s in subs]).astype(np.float32)
    xy = np.stack([s.pose[:2, 3] for s in subs])
    centre = np.array([s.centre_frame for s in subs], dtype=np.int64)
    return clouds, xy, centre, len(ds)
