"""Trajectory files that ``evo`` reads: KITTI (12 numbers a line) and TUM (time x y z quat)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from seqlpd.errors import InputError
from seqlpd.export.common import atomic_write_text, check_poses, to_quat


def write_kitti_poses(path: str | Path, poses: np.ndarray) -> Path:
    """One pose per line: the row-major 3x4 ``[R | t]`` (``evo_traj kitti``)."""
    p = check_poses(poses, what="KITTI poses")
    lines = [" ".join(f"{v:.9e}" for v in t[:3].ravel()) for t in p]
    return atomic_write_text(path, "\n".join(lines) + "\n")


def write_tum_poses(path: str | Path, poses: np.ndarray, timestamps: np.ndarray) -> Path:
    """``timestamp tx ty tz qx qy qz qw`` per line (``evo_traj tum``)."""
    p = check_poses(poses, what="TUM poses")
    ts = np.asarray(timestamps, dtype=np.float64)
    if ts.shape != (len(p),):
        raise InputError(f"TUM poses: {len(p)} poses but timestamps of shape {ts.shape}")
    if not np.isfinite(ts).all():
        raise InputError("TUM poses: timestamps hold NaN or inf")
    q = to_quat(p[:, :3, :3])
    lines = [f"{t:.9f} " + " ".join(f"{v:.9g}" for v in (*pose[:3, 3], *qi))
             for t, pose, qi in zip(ts, p, q, strict=True)]
    return atomic_write_text(path, "\n".join(lines) + "\n")
