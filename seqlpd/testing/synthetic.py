"""Deterministic synthetic inputs for the conformance checks (no data files needed)."""

from __future__ import annotations

import numpy as np


def street_cloud(n: int = 4096, seed: int = 0) -> np.ndarray:
    """An ``(n, 4)`` float32 cloud of a street: ground, two facades, poles and a car.

    The scene is deliberately asymmetric so that rotating it changes yaw-sensitive descriptors.
    """
    rng = np.random.default_rng(seed)
    parts = [0.40, 0.25, 0.15, 0.10]
    counts = [int(n * f) for f in parts]
    counts.append(n - sum(counts))
    ground = np.c_[rng.uniform(-40, 40, (counts[0], 2)), rng.normal(-1.7, 0.03, counts[0])]
    left = np.c_[rng.uniform(-30, 35, counts[1]), rng.normal(8.0, 0.1, counts[1]),
                 rng.uniform(-1.7, 9.0, counts[1])]
    right = np.c_[rng.uniform(-20, 10, counts[2]), rng.normal(-12.0, 0.1, counts[2]),
                  rng.uniform(-1.7, 4.0, counts[2])]
    poles_xy = np.array([[5.0, 6.0], [15.0, 6.5], [-10.0, -9.0], [25.0, -4.0]])
    which = rng.integers(0, len(poles_xy), counts[3])
    poles = np.c_[poles_xy[which] + rng.normal(0, 0.1, (counts[3], 2)),
                  rng.uniform(-1.7, 5.0, counts[3])]
    car = np.c_[rng.uniform(3, 7.5, counts[4]), rng.uniform(-3.5, -1.5, counts[4]),
                rng.uniform(-1.7, -0.2, counts[4])]
    xyz = np.concatenate([ground, left, right, poles, car])
    xyz = xyz[rng.permutation(len(xyz))]
    intensity = rng.uniform(0, 1, (len(xyz), 1))
    return np.hstack([xyz, intensity]).astype(np.float32)


def rotate_yaw(cloud: np.ndarray, degrees: float) -> np.ndarray:
    """The cloud turned by ``degrees`` counter-clockwise about z (extra columns kept)."""
    a = np.deg2rad(degrees)
    rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]], dtype=np.float64)
    out = cloud.copy()
    out[:, :2] = (cloud[:, :2].astype(np.float64) @ rot.T).astype(cloud.dtype)
    return out


def translate(cloud: np.ndarray, offset: tuple[float, float, float]) -> np.ndarray:
    """The cloud shifted by ``offset`` metres."""
    out = cloud.copy()
    out[:, :3] += np.asarray(offset, dtype=cloud.dtype)
    return out


def blobs(n: int = 240, dim: int = 16, k: int = 6, spread: float = 0.02,
          seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``(n, dim)`` float32 descriptors in ``k`` tight, well separated groups, and the groups."""
    rng = np.random.default_rng(seed)
    centres = rng.normal(0, 1, (k, dim))
    centres /= np.linalg.norm(centres, axis=1, keepdims=True)
    truth = np.arange(n) % k
    x = centres[truth] + rng.normal(0, spread, (n, dim))
    return x.astype(np.float32), truth


def drive(n: int = 120, dim: int = 32, revisit: tuple[int, int, int] = (95, 10, 20),
          seed: int = 0) -> np.ndarray:
    """Non-negative ``(n, dim)`` descriptors of a drive: a slow random walk plus a revisit.

    ``revisit = (start, source, length)``: frames ``start..start+length-1`` repeat frames
    ``source..`` with a little noise, as when a place is driven through again.
    """
    rng = np.random.default_rng(seed)
    steps = rng.normal(0, 0.15, (n, dim))
    x = np.abs(1.0 + np.cumsum(steps, axis=0))
    start, source, length = revisit
    length = max(0, min(length, n - start))
    x[start:start + length] = x[source:source + length] + rng.normal(0, 0.01, (length, dim))
    return np.abs(x).astype(np.float32)
