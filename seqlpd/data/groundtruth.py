"""Loop ground truth from poses: loop pairs, their direction, and PointNetVLAD tuples.

Distances are measured in the ground plane: x-y for LiDAR poses and positions, x-z for
KITTI camera poses (see :func:`camera_ground_plane`).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from seqlpd.data.poses import read_kitti_poses
from seqlpd.errors import InputError

__all__ = ["LoopGroundTruth", "TrainingTuples", "camera_ground_plane", "evaluation_neighbours",
           "ground_plane", "loop_ground_truth", "read_kitti_poses", "training_tuples"]


def ground_plane(positions_or_poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ground-plane positions ``(N, 2)`` and headings ``(N,)`` in radians.

    ``(N, 4, 4)`` LiDAR poses use x-y and the heading of their x axis (forward). For
    ``(N, 2)`` or ``(N, 3)`` positions the heading is the direction of travel.
    """
    arr = np.asarray(positions_or_poses, dtype=np.float64)
    if arr.ndim == 3 and arr.shape[1:] in ((4, 4), (3, 4)):
        pos = arr[:, :2, 3]
        heading = np.arctan2(arr[:, 1, 0], arr[:, 0, 0])
    elif arr.ndim == 2 and arr.shape[1] in (2, 3):
        pos = arr[:, :2]
        heading = travel_heading(pos)
    else:
        raise InputError(f"expected (N, 4, 4) poses or (N, 2)/(N, 3) positions, got shape "
                         f"{arr.shape}")
    if not np.isfinite(pos).all():
        raise InputError(f"positions hold NaN or inf (first at row "
                         f"{int(np.flatnonzero(~np.isfinite(pos).all(axis=1))[0])})")
    return np.ascontiguousarray(pos), heading


def camera_ground_plane(camera_poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ground-plane positions (x, z) and headings of KITTI camera poses (z is forward)."""
    cam = np.asarray(camera_poses, dtype=np.float64)
    pos = cam[:, [0, 2], 3]
    heading = np.arctan2(cam[:, 2, 2], cam[:, 0, 2])
    return np.ascontiguousarray(pos), heading


def travel_heading(pos: np.ndarray) -> np.ndarray:
    """Direction of travel at each position (central differences, ends one-sided)."""
    if len(pos) < 2:
        return np.zeros(len(pos))
    d = np.gradient(pos, axis=0)
    return np.arctan2(d[:, 1], d[:, 0])


@dataclass(frozen=True)
class LoopGroundTruth:
    """Revisit pairs of one sequence. ``pairs[k] = (query, match)`` with query > match."""

    pairs: np.ndarray
    distance: np.ndarray
    reverse: np.ndarray
    query_has_loop: np.ndarray
    positions: np.ndarray
    radius: float
    min_gap_frames: int
    min_gap_seconds: float | None
    timestamps: np.ndarray | None

    @property
    def n_loop_frames(self) -> int:
        """How many frames revisit an earlier place."""
        return int(self.query_has_loop.sum())

    def gap_ok(self, queries: np.ndarray, matches: np.ndarray) -> np.ndarray:
        """Whether each pair is far enough apart in frames (and seconds, when set)."""
        q = np.asarray(queries, dtype=np.int64)
        m = np.asarray(matches, dtype=np.int64)
        ok = np.abs(q - m) >= max(self.min_gap_frames, 1)
        if self.min_gap_seconds is not None and self.timestamps is not None:
            ok &= np.abs(self.timestamps[q] - self.timestamps[m]) >= self.min_gap_seconds
        return ok

    def is_match(self, queries: np.ndarray, matches: np.ndarray) -> np.ndarray:
        """Vectorised: whether each (query, match) lies within the radius with the gap met."""
        q = np.asarray(queries, dtype=np.int64)
        m = np.asarray(matches, dtype=np.int64)
        n = len(self.positions)
        if q.size and (min(q.min(), m.min()) < 0 or max(q.max(), m.max()) >= n):
            raise InputError(f"frame indices must lie in 0..{n - 1}")
        dist = np.linalg.norm(self.positions[q] - self.positions[m], axis=-1)
        return (dist <= self.radius) & self.gap_ok(q, m)


def loop_ground_truth(positions_or_poses: np.ndarray, *, radius: float = 4.0,
                      min_gap_frames: int = 50, min_gap_seconds: float | None = None,
                      timestamps: np.ndarray | None = None,
                      headings: np.ndarray | None = None) -> LoopGroundTruth:
    """All pairs within ``radius`` metres in the ground plane, at least the gap apart.

    A pair is reverse when the headings differ by more than 90 degrees. ``headings``
    overrides the ones derived from the input (e.g. from :func:`camera_ground_plane`).
    """
    if not np.isfinite(radius) or radius <= 0 or min_gap_frames < 0:
        raise InputError(f"radius must be > 0 and min_gap_frames >= 0 (got {radius}, "
                         f"{min_gap_frames})")
    if min_gap_seconds is not None and not (np.isfinite(min_gap_seconds)
                                            and min_gap_seconds >= 0):
        raise InputError(f"min_gap_seconds must be a finite number of seconds >= 0 (got "
                         f"{min_gap_seconds})")
    pos, head = ground_plane(positions_or_poses)
    if headings is not None:
        head = np.asarray(headings, dtype=np.float64)
    t = None
    if min_gap_seconds is not None:
        if timestamps is None:
            raise InputError("min_gap_seconds needs timestamps")
        t = np.asarray(timestamps, dtype=np.float64)
        if t.shape != (len(pos),):
            raise InputError(f"{t.size} timestamps for {len(pos)} positions")
        if len(t) > 1 and (np.diff(t) < 0).any():
            i = int(np.flatnonzero(np.diff(t) < 0)[0]) + 1
            raise InputError(f"timestamps go backwards at frame {i} ({t[i - 1]} -> {t[i]}); "
                             f"they must be non-decreasing")
    pairs = cKDTree(pos).query_pairs(radius, output_type="ndarray").astype(np.int64)
    pairs = np.sort(pairs, axis=1)[:, ::-1]  # query (later) first
    gt = LoopGroundTruth(np.empty((0, 2), np.int64), np.empty(0), np.empty(0, bool),
                         np.zeros(len(pos), bool), pos, float(radius), int(min_gap_frames),
                         min_gap_seconds, t)
    pairs = pairs[gt.gap_ok(pairs[:, 0], pairs[:, 1])] if len(pairs) else pairs.reshape(0, 2)
    pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]
    dist = np.linalg.norm(pos[pairs[:, 0]] - pos[pairs[:, 1]], axis=1)
    dh = np.angle(np.exp(1j * (head[pairs[:, 0]] - head[pairs[:, 1]])))
    has = np.zeros(len(pos), bool)
    has[pairs[:, 0]] = True
    return LoopGroundTruth(np.ascontiguousarray(pairs), dist, np.abs(dh) > np.pi / 2, has, pos,
                           float(radius), int(min_gap_frames), min_gap_seconds, t)


def read_camera_poses_ground(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    """Ground-plane positions and headings of a bare KITTI (camera) poses file."""
    return camera_ground_plane(read_kitti_poses(path))


@dataclass(frozen=True)
class TrainingTuples:
    """PointNetVLAD training tuples: positives within, negatives beyond their radii."""

    positives: list[np.ndarray]
    non_negatives: list[np.ndarray]
    """Indices within ``negative_radius``: everything else is a negative."""
    n: int

    def negatives(self, i: int) -> np.ndarray:
        """All negatives of query ``i``."""
        mask = np.ones(self.n, bool)
        mask[self.non_negatives[i]] = False
        return np.flatnonzero(mask)

    def sample_negatives(self, i: int, k: int, rng: np.random.Generator) -> np.ndarray:
        """``k`` distinct negatives of ``i`` (fewer if there are fewer)."""
        neg = self.negatives(i)
        return rng.choice(neg, size=min(k, neg.size), replace=False)


def training_tuples(positions: np.ndarray, positive_radius: float = 10.0,
                    negative_radius: float = 50.0) -> TrainingTuples:
    """Positives within ``positive_radius`` (self excluded) and non-negatives within
    ``negative_radius``, as in PointNetVLAD's training pickles."""
    if not 0 < positive_radius <= negative_radius:
        raise InputError(f"need 0 < positive_radius <= negative_radius (got "
                         f"{positive_radius}, {negative_radius})")
    pos, _ = ground_plane(positions)
    tree = cKDTree(pos)
    near = tree.query_ball_point(pos, positive_radius)
    far = tree.query_ball_point(pos, negative_radius)
    positives = [np.setdiff1d(np.asarray(p, np.int64), [i]) for i, p in enumerate(near)]
    non_neg = [np.sort(np.asarray(f, np.int64)) for f in far]
    return TrainingTuples(positives, non_neg, len(pos))


def evaluation_neighbours(database_positions: np.ndarray, query_positions: np.ndarray,
                          radius: float = 25.0) -> list[np.ndarray]:
    """For each query, the sorted database indices within ``radius`` (the 25 m protocol)."""
    db, _ = ground_plane(database_positions)
    q, _ = ground_plane(query_positions)
    hits = cKDTree(db).query_ball_point(q, radius)
    return [np.sort(np.asarray(h, np.int64)) for h in hits]
