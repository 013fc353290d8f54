"""Shared helpers of the exporters: atomic text writes and pose validation."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from seqlpd.errors import InputError, as_real_array


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to a temporary file beside ``path``, fsync it, then rename over ``path``.

    A crash mid-write leaves the previous file (or none), never a half-written one.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with tmp.open("w", encoding="utf-8", newline="") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    return path


#: How far from orthonormal (max |R^T R - I|) and from det(R) = 1 a rotation may be: float32
#: round-off of a real rotation is about 1e-7; a scale or shear is far beyond.
RIGID_TOL = 1e-3


def check_pose(pose: np.ndarray, *, what: str) -> np.ndarray:
    """Validate a finite 4x4 rigid transform and return it as float64."""
    t = as_real_array(pose, what)
    if t.shape == (3, 4):
        t = np.vstack([t, [0.0, 0.0, 0.0, 1.0]])
    if t.shape != (4, 4):
        raise InputError(f"{what}: expected a 4x4 (or 3x4) pose, got shape {t.shape}")
    if not np.isfinite(t).all():
        raise InputError(f"{what}: pose holds NaN or inf")
    _check_rigid(t[None], what)
    return t


def rotation_checks(r: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For ``(N, 3, 3)`` matrices: max ``|R^T R - I|``, ``det R``, and whether each is a
    rotation (orthonormal with determinant +1, within :data:`RIGID_TOL`)."""
    ortho = np.abs(np.einsum("nji,njk->nik", r, r) - np.eye(3)).max(axis=(1, 2))
    det = np.linalg.det(r)
    return ortho, det, (ortho <= RIGID_TOL) & (np.abs(det - 1.0) <= RIGID_TOL)


def _check_rigid(p: np.ndarray, what: str) -> None:
    """Refuse poses whose rotation is not orthonormal with determinant +1, or whose bottom
    row is not ``0 0 0 1`` (a scaled or sheared matrix is not a pose)."""
    ortho, det, rotation_ok = rotation_checks(p[:, :3, :3])
    bottom = np.abs(p[:, 3] - [0.0, 0.0, 0.0, 1.0]).max(axis=1)
    bad = np.flatnonzero(~rotation_ok | (bottom > 1e-9))
    if bad.size:
        i = int(bad[0])
        where = f"pose {i}" if len(p) > 1 else "pose"
        raise InputError(f"{what}: {where} is not rigid (max |R^T R - I| = {ortho[i]:.3g}, "
                         f"det R = {det[i]:.6g}, bottom row {p[i, 3].tolist()}); expected a "
                         f"rotation and a translation, bottom row 0 0 0 1")


def check_poses(poses: np.ndarray, *, what: str) -> np.ndarray:
    """Validate ``(N, 4, 4)`` (or ``(N, 3, 4)``) finite poses and return them as float64."""
    p = as_real_array(poses, what)
    if p.ndim != 3 or p.shape[1:] not in ((4, 4), (3, 4)):
        raise InputError(f"{what}: expected (N, 4, 4) poses, got shape {p.shape}")
    if not np.isfinite(p).all():
        bad = int(np.flatnonzero(~np.isfinite(p).all(axis=(1, 2)))[0])
        raise InputError(f"{what}: pose {bad} holds NaN or inf")
    if p.shape[1] == 3:
        bottom = np.broadcast_to([0.0, 0.0, 0.0, 1.0], (len(p), 1, 4))
        p = np.concatenate([p, bottom], axis=1)
    if len(p):
        _check_rigid(p, what)
    return p


def to_quat(rotation: np.ndarray) -> np.ndarray:
    """``(..., 3, 3)`` rotations to ``(..., 4)`` unit quaternions ``qx qy qz qw``."""
    from scipy.spatial.transform import Rotation

    return np.asarray(Rotation.from_matrix(rotation).as_quat())


def from_quat(q: np.ndarray) -> np.ndarray:
    """``qx qy qz qw`` quaternions to rotation matrices."""
    from scipy.spatial.transform import Rotation

    return np.asarray(Rotation.from_quat(q).as_matrix())
