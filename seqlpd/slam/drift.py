"""Drifting odometry made from a ground-truth trajectory, for testing pose-graph back ends:
each relative motion of the truth is composed with a small planar error (a constant yaw bias
plus Gaussian noise in yaw and position), so the error grows along the drive as a real
front end's does."""

from __future__ import annotations

import numpy as np


def planar(x: float, y: float, yaw: float) -> np.ndarray:
    """A 4x4 rigid transform: a turn ``yaw`` about z and a shift ``(x, y)``."""
    t = np.eye(4)
    c, s = np.cos(yaw), np.sin(yaw)
    t[:2, :2] = [[c, -s], [s, c]]
    t[:2, 3] = x, y
    return t


def drifting_odometry(truth: np.ndarray, *, yaw_bias: float = 0.0015, yaw_noise: float = 5e-4,
                      xy_noise: float = 0.01, seed: int = 0) -> np.ndarray:
    """``(N, 4, 4)`` odometry poses that start at ``truth[0]`` and drift (radians and metres
    per step)."""
    rng = np.random.default_rng(seed)
    out = [np.asarray(truth[0], np.float64)]
    for i in range(1, len(truth)):
        rel = np.linalg.inv(truth[i - 1]) @ truth[i]
        dx, dy = rng.normal(0.0, xy_noise, 2)
        err = planar(float(dx), float(dy), yaw_bias + float(rng.normal(0.0, yaw_noise)))
        out.append(out[-1] @ rel @ err)
    return np.stack(out)
