"""A scene: a world, a sensor and the poses driven through it, ready to render frame by frame."""

from __future__ import annotations

import hashlib
import itertools
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from seqlpd.errors import ConfigError, available
from seqlpd.sim.network import build_network
from seqlpd.sim.populate import Layout, Populator
from seqlpd.sim.sensor import SensorModel, get_sensor, scan
from seqlpd.sim.shapes import ShapeBuilder
from seqlpd.sim.terrain import Terrain, add_curbs, densify, path_heights, rasterise_roads
from seqlpd.sim.trajectory import (
    DEMO_LANES,
    DEMO_NODES,
    KITTI_TR,
    LANE,
    drive,
    load_kitti_trajectory,
    pose_from,
    random_route,
    route_centreline,
    tr_matrix,
    visit_indices,
)
from seqlpd.sim.world import Traffic, World

#: bump when the output for a given seed changes, so cached sequences are rebuilt
SIM_VERSION = 1
ROUTES = ("procedural", "demo", "kitti")
RES = 0.5
FRAME_DT = 0.1


@dataclass
class Scene:
    """Everything needed to render frame ``i`` on its own (frames are independent)."""

    seed: int
    world: World
    sensor: SensorModel
    poses: np.ndarray
    visits: np.ndarray
    traffic: Traffic
    tr: np.ndarray
    meta: dict[str, Any]
    _dirs: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self._dirs = self.sensor.directions()

    @property
    def times(self) -> np.ndarray:
        """Frame timestamps (s) at 10 Hz."""
        return np.arange(len(self.poses)) * FRAME_DT

    def __len__(self) -> int:
        return len(self.poses)

    def render(self, i: int) -> np.ndarray:
        """The ``(N, 4)`` float32 scan of frame ``i`` in the sensor frame."""
        pose = self.poses[i]
        xy = pose[:2, 3]
        reach = self.sensor.max_range
        tables = self.world.shapes_near(xy, reach, int(self.visits[i]))
        tables.append(self.traffic.shapes(float(self.times[i]), xy, reach, self.world.terrain))
        rng = np.random.default_rng([self.seed, int(i), 0x5CA9])
        return scan(self.sensor, pose, self.world.terrain, tables, rng, self._dirs)


def _grid(points: np.ndarray, margin: float) -> tuple[float, float, tuple[int, int]]:
    lo = points.min(axis=0) - margin
    hi = points.max(axis=0) + margin
    nx = int(np.ceil((hi[0] - lo[0]) / RES)) + 1
    ny = int(np.ceil((hi[1] - lo[1]) / RES)) + 1
    return float(lo[0]), float(lo[1]), (ny, nx)


def _rolling_hills(rng: np.random.Generator, x0: float, y0: float,
                   shape: tuple[int, int]) -> tuple[np.ndarray, list[list[float]]]:
    """Sum of three long plane waves: tens of metres of relief, slopes under ~7 degrees."""
    xs = x0 + np.arange(shape[1]) * RES
    ys = y0 + np.arange(shape[0]) * RES
    gx, gy = np.meshgrid(xs, ys)
    h = np.zeros(shape)
    waves = []
    for _ in range(3):
        amp, lam = rng.uniform(7.0, 13.0), rng.uniform(700, 1500)
        ang, phase = rng.uniform(0, np.pi), rng.uniform(0, 2 * np.pi)
        h += amp * np.sin(2 * np.pi * (gx * np.cos(ang) + gy * np.sin(ang)) / lam + phase)
        waves.append([round(float(v), 6) for v in (amp, lam, ang, phase)])
    return h, waves


def build_scene(seed: int, frames: int, route: str = "procedural",
                trajectory: Path | None = None, sensor: str = "vlp16") -> Scene:
    """Build the world and the drive. ``frames`` = 0 means the whole demo or trajectory."""
    model = get_sensor(sensor)
    if route not in ROUTES:
        raise ConfigError(f"unknown route {route!r}; {available(ROUTES)}", key="route")
    if trajectory is not None:
        route = "kitti"
    elif route == "kitti":
        raise ConfigError("route 'kitti' needs a trajectory file (a KITTI poses.txt)",
                          key="trajectory")
    if frames < 0 or (frames == 0 and route == "procedural"):
        raise ConfigError(f"frames must be a positive number (got {frames}); 0 means 'all' only "
                          "for the demo route or a trajectory", key="frames")
    rngs = [np.random.default_rng([seed, k]) for k in range(6)]
    if route == "kitti":
        assert trajectory is not None
        return _kitti_scene(seed, frames, Path(trajectory), model, rngs)
    return _network_scene(seed, frames, route, model, rngs)


def _network_scene(seed: int, frames: int, route: str, model: SensorModel,
                   rngs: list[np.random.Generator]) -> Scene:
    demo = route == "demo"
    protected = frozenset(tuple(sorted((a, b))) for a, b in itertools.pairwise(DEMO_NODES))
    if demo:
        net = build_network(rngs[0], 4, 3, (56.0, 68.0), protected=protected)  # type: ignore[arg-type]
        nodes, lanes = DEMO_NODES, DEMO_LANES
    else:
        net = build_network(rngs[0], 5, 5, (60.0, 130.0))
        nodes, lanes = random_route(net, rngs[4], 1.3 * frames + 60.0)
    layout = Layout(half_width=8.5, parked_offset=7.4)
    allpts = np.concatenate(net.polylines())
    x0, y0, shape = _grid(allpts, model.max_range + 30.0)
    hills, waves = _rolling_hills(rngs[1], x0, y0, shape)
    road_dist = rasterise_roads(net.polylines(), x0, y0, RES, shape)
    terrain = Terrain(x0, y0, RES, add_curbs(hills, road_dist, layout.half_width), road_dist,
                      layout.half_width)
    builder = ShapeBuilder()
    pop = Populator(rngs[2], terrain, layout, builder)
    for line in net.polylines():
        pop.road(line)
    centre, offset = route_centreline(net, nodes, lanes)
    xy, yaw = drive(centre, offset, frames, rngs[3])
    poses = pose_from(xy, yaw, terrain, model.mount_height)
    traffic = Traffic.along(centre, rngs[5], (-0.5 * LANE, -1.5 * LANE), (0.5 * LANE, 1.5 * LANE))
    meta = {"route": route, "route_nodes": [list(n) for n in nodes], "route_lanes": lanes,
            "network": {"nodes": len(net.nodes), "roads": len(net.edges)}, "hills": waves}
    return _finish(seed, terrain, builder, pop, model, poses, traffic,
                   tr_matrix(KITTI_TR["2011_10_03"]), layout, meta)


def _kitti_scene(seed: int, frames: int, path: Path, model: SensorModel,
                 rngs: list[np.random.Generator]) -> Scene:
    poses, tr = load_kitti_trajectory(path)
    if frames > len(poses):
        raise ConfigError(f"{path} has {len(poses)} poses, asked for {frames} frames",
                          key="frames")
    if frames:
        poses = poses[:frames]
    layout = Layout(half_width=6.5, parked_offset=5.0, end_clearance=0.0)
    xy = poses[:, :2, 3]
    ground = np.concatenate([xy, poses[:, 2:3, 3] - model.mount_height], axis=1)
    x0, y0, shape = _grid(xy, model.max_range + 30.0)
    road_dist = rasterise_roads([xy], x0, y0, RES, shape)
    h = path_heights(ground, x0, y0, RES, shape)
    terrain = Terrain(x0, y0, RES, add_curbs(h, road_dist, layout.half_width), road_dist,
                      layout.half_width)
    builder = ShapeBuilder()
    pop = Populator(rngs[2], terrain, layout, builder)
    pop.road(densify(xy, 1.0)[:, :2], skip_ends=False)
    # KITTI's ground truth disagrees with itself by metres in height between passes over the
    # same road; one terrain cannot match both, so the sensor is re-seated on the terrain
    # (x, y and orientation stay the real ones)
    poses = poses.copy()
    seat = terrain.height(xy[:, 0], xy[:, 1]) + model.mount_height
    reseat = np.abs(poses[:, 2, 3] - seat)
    poses[:, 2, 3] = seat
    traffic = Traffic.along(xy, rngs[5], (0.0,), (3.0,))
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    meta = {"route": "kitti", "trajectory": {"name": path.name, "sha256": digest,
                                             "poses": len(poses),
                                             "height_reseat_m_median":
                                                 round(float(np.median(reseat)), 3),
                                             "height_reseat_m_max": round(float(reseat.max()), 3)}}
    return _finish(seed, terrain, builder, pop, model, poses, traffic, tr, layout, meta)


def _finish(seed: int, terrain: Terrain, builder: ShapeBuilder, pop: Populator,
            model: SensorModel, poses: np.ndarray, traffic: Traffic, tr: np.ndarray,
            layout: Layout, meta: dict[str, Any]) -> Scene:
    world = World(seed, terrain, builder.tables(), dict(sorted(pop.counts.items())))
    visits = visit_indices(poses[:, :2, 3])
    z = poses[:, 2, 3]
    meta = {
        "simulator_version": SIM_VERSION,
        "seed": seed,
        "frames": len(poses),
        "sensor": {"name": model.name, "beams": model.beams, "columns": model.ncols,
                   "max_range": model.max_range, "range_noise": model.range_noise,
                   "dropout": model.dropout, "spurious_per_scan": model.spurious_per_scan,
                   "mount_height": model.mount_height},
        "layout": {"road_half_width": layout.half_width, "parked_offset": layout.parked_offset,
                   "lane_width": LANE},
        "objects": world.counts,
        "shapes": {k: len(t) for k, t in sorted(world.tables.items())},
        "moving_cars": len(traffic.s0),
        "height_range_m": round(float(z.max() - z.min()), 3),
        "max_visit_index": int(visits.max()),
        "frame_dt": FRAME_DT,
        **meta,
    }
    return Scene(seed, world, model, poses, visits, traffic, tr, meta)
