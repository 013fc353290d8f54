"""Fixed-size clouds for descriptors: single scans cut or prepared to N points, and
PointNetVLAD submaps.

Both are deterministic by seed and stream over a dataset: the submap builder holds only
the scans of the current ~20 m window.
"""

from __future__ import annotations

import logging
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Literal

import numpy as np

from seqlpd.core.columns import column_bounds
from seqlpd.core.dataset import Dataset
from seqlpd.errors import DataError, InputError

logger = logging.getLogger(__name__)

Ground = Literal["ransac", "height", "none"]


def cut_scan(points: np.ndarray, n: int = 4096, *, seed: int = 0) -> np.ndarray:
    """``n`` points of a scan, drawn without replacement (deterministic by ``seed``).

    With fewer than ``n`` points every point is kept and the rest are drawn with
    replacement; a warning says so.
    """
    pts = np.asarray(points)
    if pts.ndim != 2 or pts.shape[0] == 0:
        raise InputError(f"cut_scan needs a non-empty (N, C) cloud, got shape {pts.shape}")
    rng = np.random.default_rng(seed)
    if pts.shape[0] >= n:
        return pts[np.sort(rng.choice(pts.shape[0], n, replace=False))]
    logger.warning("scan has %d points, fewer than %d: repeating %d randomly chosen points",
                   pts.shape[0], n, n - pts.shape[0])
    extra = rng.choice(pts.shape[0], n - pts.shape[0], replace=True)
    return pts[np.concatenate([np.arange(pts.shape[0]), extra])]


def remove_ground(points: np.ndarray, method: Ground = "ransac", *, seed: int = 0,
                  threshold: float = 0.25, sensor_height: float = 1.73) -> np.ndarray:
    """Drop ground points of a scan in its sensor frame (z up).

    ``ransac`` fits a near-horizontal plane to the lower half of the points (it follows
    slopes); ``height`` drops points below ``-sensor_height + threshold``.
    """
    if method == "none":
        return points
    z = points[:, 2]
    if method == "height":
        return points[z > -sensor_height + threshold]
    if method != "ransac":
        raise InputError(f"unknown ground removal {method!r}; valid: ransac, height, none")
    rng = np.random.default_rng(seed)
    low = points[z <= np.median(z), :3]
    if low.shape[0] < 3:
        return points
    probe = low[rng.choice(low.shape[0], min(low.shape[0], 2000), replace=False)]
    trip = low[rng.integers(0, low.shape[0], size=(200, 3))]
    normal = np.cross(trip[:, 1] - trip[:, 0], trip[:, 2] - trip[:, 0])
    norm = np.linalg.norm(normal, axis=1)
    good = norm > 1e-9
    normal = normal[good] / norm[good, None]
    normal *= np.sign(normal[:, 2:3] + 1e-12)
    flat = normal[:, 2] > np.cos(np.radians(20.0))  # ground tilts at most 20 degrees
    if not flat.any():
        return points
    normal, origin = normal[flat], trip[good][flat, 0]
    d = -np.einsum("ij,ij->i", normal, origin)
    off = probe @ normal.T  # (probes, planes): in place, several times faster than chained
    off += d
    np.abs(off, out=off)
    inliers = np.count_nonzero(off < threshold, axis=0)
    best = int(np.argmax(inliers))
    dist = points[:, :3] @ normal[best] + d[best]
    return points[dist > threshold]


def _voxel_keys(points: np.ndarray, voxel: float,
                bounds: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """One int64 per point naming its ``voxel``-sized cube (np.unique on rows, axis=0, is
    many times slower than on these). ``bounds``, the points' per-axis minimum and maximum
    when the caller has them already: floor(x / voxel) is monotone in x, so the keys'
    extremes are those of the bounds."""
    lo, hi = bounds if bounds is not None else column_bounds(points[:, :3])
    first = np.floor(lo / voxel).astype(np.int64)
    span = np.floor(hi / voxel).astype(np.int64) - first + 1

    def cells(c: int) -> np.ndarray:  # one column at a time: strided (N, 3) maths is slower
        k = np.floor(points[:, c] / voxel).astype(np.int64)
        k -= first[c]
        return k

    keys = cells(0)
    keys *= span[1]
    keys += cells(1)
    keys *= span[2]
    keys += cells(2)
    return keys


def voxel_count(points: np.ndarray, voxel: float) -> int:
    """How many points :func:`voxel_downsample` leaves, without computing them."""
    return VoxelCounter(points).count(voxel)


class VoxelCounter:
    """:func:`voxel_count` of one cloud at many voxel sizes, as :func:`downsample_to`'s
    search asks it: the coordinates are laid out once, column by column, and each voxel's
    keys are built in float64, exact while the grid has fewer than 2**53 cells."""

    def __init__(self, points: np.ndarray) -> None:
        xyz = np.asarray(points, np.float64)[:, :3]
        self._lo, self._hi = column_bounds(xyz)
        self._xyz = xyz
        self._cols = np.ascontiguousarray(xyz.T)

    def count(self, voxel: float) -> int:
        """Occupied ``voxel``-sized cubes."""
        first = np.floor(self._lo / voxel)
        span = np.floor(self._hi / voxel) - first + 1
        cells = float(np.prod(span))
        if cells >= 2.0 ** 53:  # float keys would round
            flat: np.ndarray = _voxel_keys(self._xyz, voxel, (self._lo, self._hi))
        else:
            k = np.floor(self._cols / voxel)
            k -= first[:, None]
            flat = k[0] * span[1]
            flat += k[1]
            flat *= span[2]
            flat += k[2]
            if cells <= 8 * flat.size:  # a small grid: count its occupied cells directly
                return int(np.count_nonzero(np.bincount(flat.astype(np.intp))))
        flat.sort()
        return int(np.count_nonzero(flat[1:] != flat[:-1])) + min(flat.size, 1)


def canonical_order(points: np.ndarray) -> np.ndarray:
    """The permutation that sorts rows by x, then y, then z, ties kept in input order:
    ``np.lexsort(points[:, :3].T[::-1])``, several times faster on a scan.

    Only rows that share an x with another row need the other keys, and in a scan they are
    few, so one sort of x and a lexsort of those rows replace the three-key sort.
    """
    xyz = points[:, :3]
    if not np.isfinite(xyz).all():  # NaN sorts by its own rules: leave it to lexsort
        return np.lexsort(xyz.T[::-1])
    order = np.argsort(xyz[:, 0])
    x = xyz[order, 0]
    tied = np.flatnonzero(x[1:] == x[:-1])
    if tied.size:
        at = np.union1d(tied, tied + 1)  # every position of a run of equal x, in order
        rows = order[at]
        sub = xyz[rows]
        # the row index last: rows equal in x, y and z stay in input order, as lexsort keeps
        order[at] = rows[np.lexsort((rows, sub[:, 2], sub[:, 1], sub[:, 0]))]
    return order


def voxel_downsample(points: np.ndarray, voxel: float) -> np.ndarray:
    """Centroid of the points in each occupied ``voxel``-sized cube, in the order of the
    cubes' keys.

    A scan lists neighbouring points together, so consecutive points often share a cube:
    only the first key of each run is sorted, and every point inherits its run's cube. The
    sums still run over the points in their order, so the centroids are those of
    ``np.unique`` on all keys, to the bit.
    """
    if len(points) == 0:
        return np.zeros((0, 3))
    keys = _voxel_keys(points, voxel)
    change = np.empty(keys.size, dtype=bool)
    change[0] = True
    np.not_equal(keys[1:], keys[:-1], out=change[1:])
    starts = np.flatnonzero(change)
    _, run_cube = np.unique(keys[starts], return_inverse=True)
    inv = np.repeat(run_cube, np.diff(starts, append=keys.size))
    counts = np.bincount(inv)
    out = np.empty((counts.size, 3))
    for c in range(3):
        out[:, c] = np.bincount(inv, weights=points[:, c], minlength=counts.size)
    return out / counts[:, None]


def downsample_to(points: np.ndarray, n: int = 4096, *, seed: int = 0,
                  start_voxel: float = 0.1) -> np.ndarray:
    """Voxel-downsample with the smallest voxel that leaves at most ``n`` points, then fill
    to exactly ``n`` with original points drawn at random (deterministic by ``seed``)."""
    pts = np.asarray(points, dtype=np.float64)[:, :3]
    if pts.shape[0] == 0:
        raise InputError("cannot make a submap from an empty cloud")
    # The search needs only counts; the centroids are computed once, for the voxel chosen.
    counter = VoxelCounter(pts)
    lo, hi = 0.0, start_voxel
    while counter.count(hi) > n:
        lo, hi = hi, hi * 2.0
    for _ in range(10):  # bisect towards the largest count that still fits
        if lo <= 0.0 or hi - lo < 1e-3:
            break
        mid = 0.5 * (lo + hi)
        if counter.count(mid) <= n:
            hi = mid
        else:
            lo = mid
    best = voxel_downsample(pts, hi)
    if best.shape[0] < n:
        rng = np.random.default_rng(seed)
        fill = pts[rng.choice(pts.shape[0], n - best.shape[0], replace=pts.shape[0] < n)]
        best = np.concatenate([best, fill])
    return best


def scan_cloud(points: np.ndarray, n: int | None, *, ground: bool, seed: int = 0) -> np.ndarray:
    """A raw scan as a learned descriptor's ``(n, 3)`` cloud: ground removed (RANSAC) if
    ``ground``, then resampled to ``n`` points (``None``: not resampled).

    The learned descriptors (:meth:`seqlpd.descriptors.learned.LearnedDescriptor.prepare`)
    and the scan training sets (:func:`seqlpd.training.data.sim_places`) both call this, so
    a network trains on the clouds the pipeline feeds it.
    """
    pts = np.asarray(points, dtype=np.float64)[:, :3]
    if ground or (n is not None and pts.shape[0] != n):
        # RANSAC and the random fill draw points by index: a canonical order first, and one
        # seed for every cloud, make the result depend on the cloud alone, not on its point
        # order or its place in a batch.
        pts = pts[canonical_order(pts)]
    if ground:
        pts = remove_ground(pts, "ransac", seed=seed)
    if n is not None and pts.shape[0] != n:
        pts = downsample_to(pts, n, seed=seed)
    return pts


def normalise(points: np.ndarray, mean_radius: float = 0.5) -> np.ndarray:
    """Centre on the centroid, scale to mean distance ``mean_radius``, clip to [-1, 1]^3."""
    c = points - points.mean(axis=0)
    scale = np.linalg.norm(c, axis=1).mean()
    if scale <= 0:
        raise InputError("cannot normalise a cloud whose points all coincide")
    out = c * (mean_radius / scale)
    clipped = int((np.abs(out) > 1.0).any(axis=1).sum())
    if clipped:
        logger.debug("clipped %d of %d submap points to [-1, 1]^3", clipped, len(out))
    return np.clip(out, -1.0, 1.0).astype(np.float32)


def canonical_yaw(points: np.ndarray) -> np.ndarray:
    """Turn a cloud about z (around its centroid) so that its main horizontal axis is x.

    The axis comes from the PCA of the x-y coordinates; its sign makes the third moment of
    the points along it positive, so the result depends on the cloud's shape alone and not
    on the heading it was recorded at (a road driven the other way gives the same cloud).
    The second axis follows from the first, so the turn is a rotation, never a mirror. A
    cloud with no third moment along its main axis keeps that axis' eigenvector sign.
    """
    pts = np.array(points, dtype=np.float64, copy=True)
    centre = pts[:, :2].mean(axis=0)
    xy = pts[:, :2] - centre
    _, vec = np.linalg.eigh(xy.T @ xy)
    major = vec[:, 1]
    if float(np.sum((xy @ major) ** 3)) < 0.0:
        major = -major
    axes = np.array([[major[0], -major[1]], [major[1], major[0]]])   # columns: major, left
    pts[:, :2] = xy @ axes + centre
    return pts


@dataclass(frozen=True)
class Submap:
    """A PointNetVLAD-style submap, in the orientation of its centre frame's pose."""

    index: int
    centre_frame: int
    frames: tuple[int, int]
    """First and last frame (inclusive) accumulated."""
    points: np.ndarray
    pose: np.ndarray


def pointnetvlad_submaps(dataset: Dataset, *, length: float = 20.0, stride: float = 10.0,
                         n_points: int = 4096, ground: Ground = "ransac",
                         seed: int = 0) -> Iterator[Submap]:
    """Stream PointNetVLAD submaps over a posed dataset.

    Each submap accumulates the scans of ``length`` metres of trajectory, removes their
    ground (RANSAC plane per scan by default), downsamples to ``n_points`` and normalises.
    A new submap starts every ``stride`` metres. Only the current window is in memory.
    """
    poses = dataset.poses
    if poses is None:
        raise DataError(f"{type(dataset).__name__}: PointNetVLAD submaps need poses")
    travelled = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1))]
    window: deque[tuple[int, np.ndarray]] = deque()
    next_end = length
    k = 0
    for i in range(len(dataset)):
        frame = dataset[i]
        pts = remove_ground(frame.points[:, :3], ground, seed=seed + i)
        world = pts @ poses[i, :3, :3].T + poses[i, :3, 3]
        window.append((i, world))
        while travelled[i] - travelled[window[0][0]] > length:
            window.popleft()
        last = i == len(dataset) - 1
        if travelled[i] + 1e-9 >= next_end or (last and k == 0):
            yield _make_submap(k, window, poses, travelled, n_points, seed)
            k += 1
            next_end = travelled[i] + stride


def _make_submap(k: int, window: deque[tuple[int, np.ndarray]], poses: np.ndarray,
                 travelled: np.ndarray, n_points: int, seed: int) -> Submap:
    first, last = window[0][0], window[-1][0]
    mid_dist = 0.5 * (travelled[first] + travelled[last])
    centre = first + int(np.argmin(np.abs(travelled[first:last + 1] - mid_dist)))
    cloud = np.concatenate([w for _, w in window])
    if cloud.shape[0] == 0:
        raise DataError(f"submap {k} (frames {first}-{last}) has no points left after ground "
                        f"removal")
    inv = np.linalg.inv(poses[centre])
    local = cloud @ inv[:3, :3].T + inv[:3, 3]
    pts = normalise(downsample_to(local, n_points, seed=seed + k))
    return Submap(k, centre, (first, last), pts, poses[centre].copy())
