"""Routes: procedural drives over the road network, the built-in demo loop, and real KITTI paths.

Poses are LiDAR sensor-to-world 4x4 matrices in a z-up world frame.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from seqlpd.errors import ConfigError, DataError
from seqlpd.sim.network import Node, RoadNetwork
from seqlpd.sim.terrain import Terrain, densify

LANE = 3.2

#: KITTI velodyne-to-camera extrinsics (``Tr`` of calib.txt) for the two recording days
KITTI_TR = {
    "2011_10_03": [4.276802385584e-04, -9.999672484946e-01, -8.084491683471e-03,
                   -1.198459927713e-02, -7.210626507497e-03, 8.081198471645e-03,
                   -9.999413164504e-01, -5.403984729748e-02, 9.999738645903e-01,
                   4.859485810390e-04, -7.206933692422e-03, -2.921968648686e-01],
    "2011_09_30": [-1.857739385241e-03, -9.999659513510e-01, -8.039975204516e-03,
                   -4.784029760483e-03, -6.481465826011e-03, 8.051860151134e-03,
                   -9.999466081774e-01, -7.337429464231e-02, 9.999773098287e-01,
                   -1.805528627661e-03, -6.496203536139e-03, -3.339968064433e-01],
}
#: sequence number -> recording day (03 is from a third day; its Tr is not bundled)
KITTI_DAY = {0: "2011_10_03", 1: "2011_10_03", 2: "2011_10_03",
             **{k: "2011_09_30" for k in range(4, 11)}}

#: the demo: a block loop, the first road again in another lane, then back the other way
DEMO_NODES: list[Node] = [(0, 0), (1, 0), (1, 1), (0, 1), (0, 0), (1, 0), (2, 0), (2, 1), (1, 1),
                          (1, 0), (0, 0)]
DEMO_LANES: list[int] = [0, 0, 0, 0, 1, 0, 0, 0, 0, 0]


def tr_matrix(values: list[float]) -> np.ndarray:
    """A 4x4 matrix from 12 row-major numbers."""
    m = np.eye(4)
    m[:3, :] = np.asarray(values, dtype=np.float64).reshape(3, 4)
    return m


def random_route(network: RoadNetwork, rng: np.random.Generator,
                 length: float) -> tuple[list[Node], list[int]]:
    """A random walk over intersections (no U-turns) at least ``length`` metres long."""
    start = sorted(network.nodes)[int(rng.integers(len(network.nodes)))]
    nodes = [start]
    lanes: list[int] = []
    total = 0.0
    while total < length:
        here = nodes[-1]
        options = [n for n in network.neighbours(here) if len(nodes) < 2 or n != nodes[-2]]
        nxt = options[int(rng.integers(len(options)))]
        leg = network.leg(here, nxt)
        total += float(np.sum(np.hypot(*np.diff(leg, axis=0).T)))
        nodes.append(nxt)
        lanes.append(int(rng.random() < 0.3))
    return nodes, lanes


def route_centreline(network: RoadNetwork, nodes: list[Node],
                     lanes: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """Dense (0.5 m) driven path before lane offset, and the signed lateral offset per sample.

    Corners are rounded and lane changes ramped by Gaussian smoothing of the joined legs.
    """
    pts, off = [], []
    for k in range(len(nodes) - 1):
        leg = densify(network.leg(nodes[k], nodes[k + 1]), 0.5)
        if k > 0:
            leg = leg[1:]
        pts.append(leg)
        off.append(np.full(len(leg), -LANE * (0.5 + lanes[k])))
    p = np.concatenate(pts)
    o = np.concatenate(off)
    p = ndimage.gaussian_filter1d(p, 8.0, axis=0, mode="nearest")
    o = ndimage.gaussian_filter1d(o, 20.0, mode="nearest")
    return p, o


def pose_from(xy: np.ndarray, yaw: np.ndarray, terrain: Terrain, mount: float) -> np.ndarray:
    """Sensor poses standing on the terrain, pitched and rolled with its slope."""
    gx, gy = terrain.gradient(xy[:, 0], xy[:, 1], 1.5)
    c, s = np.cos(yaw), np.sin(yaw)
    slope_f = gx * c + gy * s
    slope_l = -gx * s + gy * c
    pitch = -np.arctan(slope_f)
    roll = np.arctan(slope_l)
    cp, sp, cr, sr = np.cos(pitch), np.sin(pitch), np.cos(roll), np.sin(roll)
    n = len(yaw)
    rz = np.zeros((n, 3, 3))
    rz[:, 0, 0], rz[:, 0, 1], rz[:, 1, 0], rz[:, 1, 1], rz[:, 2, 2] = c, -s, s, c, 1
    ry = np.zeros((n, 3, 3))
    ry[:, 0, 0], ry[:, 0, 2], ry[:, 2, 0], ry[:, 2, 2], ry[:, 1, 1] = cp, sp, -sp, cp, 1
    rx = np.zeros((n, 3, 3))
    rx[:, 1, 1], rx[:, 1, 2], rx[:, 2, 1], rx[:, 2, 2], rx[:, 0, 0] = cr, -sr, sr, cr, 1
    poses = np.tile(np.eye(4), (n, 1, 1))
    poses[:, :3, :3] = rz @ ry @ rx
    poses[:, 0, 3], poses[:, 1, 3] = xy[:, 0], xy[:, 1]
    poses[:, 2, 3] = terrain.height(xy[:, 0], xy[:, 1]) + mount
    return poses


def drive(centre: np.ndarray, offset: np.ndarray, frames: int, rng: np.random.Generator,
          step: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Sample ``frames`` positions (0: as many as the path holds) along the laned path at
    about ``step`` m per frame. Speed drifts smoothly by +/-15% and drops in curves.

    Returns (xy, yaw).
    """
    tan = np.gradient(centre, axis=0)
    tan /= np.linalg.norm(tan, axis=1, keepdims=True) + 1e-12
    nrm = np.stack([-tan[:, 1], tan[:, 0]], 1)
    lane = centre + nrm * offset[:, None]
    seg = np.hypot(*np.diff(lane, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    heading = np.unwrap(np.arctan2(tan[:, 1], tan[:, 0]))
    curv = np.abs(np.gradient(heading) / np.maximum(np.gradient(s), 1e-6))
    n = int(s[-1] / (0.3 * step)) + 2
    drift = ndimage.gaussian_filter1d(rng.standard_normal(n), 15.0, mode="wrap")
    ds = step * (1 + 0.15 * drift / (np.abs(drift).max() + 1e-9))
    ds_curve = np.interp(np.cumsum(ds), s, 1.0 / (1.0 + 8.0 * curv))
    sf = np.concatenate([[0.0], np.cumsum(ds * ds_curve)[:-1]]) + 1.0
    room = int(np.searchsorted(sf, s[-1] - 1.0))
    if frames == 0:
        frames = room
    if frames > room:
        raise ConfigError(f"the route is {s[-1]:.0f} m long, room for {room} frames at "
                          f"{step} m per frame; asked for {frames}", key="frames")
    sf = sf[:frames]
    xy = np.stack([np.interp(sf, s, lane[:, 0]), np.interp(sf, s, lane[:, 1])], 1)
    yaw = np.interp(sf, s, heading)
    return xy, yaw


def load_kitti_trajectory(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Camera poses of a KITTI poses file as LiDAR poses ``inv(Tr) @ P @ Tr``, plus ``Tr``.

    ``Tr`` comes from a ``calib.txt`` beside the file when there is one, else from the bundled
    extrinsics of the recording day of sequence ``NN`` (from the file name).
    """
    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path}: trajectory file not found")
    try:
        vals = np.loadtxt(path, dtype=np.float64, ndmin=2)
    except ValueError as exc:
        raise DataError(f"{path}: not a KITTI poses file (12 numbers per line): {exc}") from exc
    if vals.shape[1] != 12 or len(vals) < 2:
        raise DataError(f"{path}: expected 12 numbers per line and at least 2 lines, "
                        f"got shape {vals.shape}")
    if not np.all(np.isfinite(vals)):
        raise DataError(f"{path}: contains NaN or inf values")
    tr = _find_tr(path)
    cam = np.tile(np.eye(4), (len(vals), 1, 1))
    cam[:, :3, :] = vals.reshape(-1, 3, 4)
    return np.linalg.inv(tr) @ cam @ tr, tr


def _find_tr(path: Path) -> np.ndarray:
    calib = path.parent / "calib.txt"
    if calib.is_file():
        for line in calib.read_text().splitlines():
            if line.startswith("Tr:"):
                nums = [float(v) for v in line.split()[1:]]
                if len(nums) != 12:
                    raise DataError(f"{calib}: Tr line has {len(nums)} numbers, expected 12")
                return tr_matrix(nums)
    m = re.match(r"(\d{2})", path.name)
    day = KITTI_DAY.get(int(m.group(1))) if m else None
    return tr_matrix(KITTI_TR[day or "2011_10_03"])


def visit_indices(xy: np.ndarray, radius: float = 10.0, gap: int = 50) -> np.ndarray:
    """For each frame, how many separate earlier passes came within ``radius`` metres.

    Earlier frames closer than ``gap`` frames count as the current pass. A pass is a run of
    nearby frames without a break of more than ``gap`` frames.
    """
    tree = cKDTree(xy)
    out = np.zeros(len(xy), dtype=np.int64)
    for i, near in enumerate(tree.query_ball_point(xy, radius)):
        prev = np.sort(np.asarray([j for j in near if j < i - gap], dtype=np.int64))
        if len(prev):
            out[i] = 1 + int(np.sum(np.diff(prev) > gap))
    return out
