"""Synthetic descriptor streams with known loops, for matcher and clustering tests.

A vehicle drives a route; the descriptor of a place is a smooth random-feature embedding of
its 2D position plus per-visit noise, so revisits (in either direction) look alike.
"""

from __future__ import annotations

import numpy as np


def route_with_loops(n_lap: int = 300, spacing: float = 1.0) -> np.ndarray:
    """Positions of a drive: a square lap, the lap again, then the lap in reverse."""
    side = n_lap * spacing / 4
    t = np.linspace(0, 4 * side, n_lap, endpoint=False)
    pts = []
    for s in t:
        k, r = divmod(s, side)
        corners = [(0, 0), (side, 0), (side, side), (0, side)]
        (x0, y0), (x1, y1) = corners[int(k)], corners[(int(k) + 1) % 4]
        f = r / side
        pts.append((x0 + f * (x1 - x0), y0 + f * (y1 - y0)))
    lap = np.asarray(pts)
    return np.concatenate([lap, lap, lap[::-1]])


def place_descriptors(xy: np.ndarray, dim: int = 64, noise: float = 0.15,
                      scale: float = 8.0, seed: int = 0) -> np.ndarray:
    """Unit-norm descriptors of positions: random Fourier features plus noise."""
    rng = np.random.default_rng(seed)
    w = rng.normal(size=(2, dim)) / scale
    b = rng.uniform(0, 2 * np.pi, dim)
    d = np.cos(xy @ w + b) + noise * rng.normal(size=(len(xy), dim))
    return (d / np.linalg.norm(d, axis=1, keepdims=True)).astype(np.float32)


def clustered_descriptors(n: int, dim: int = 256, n_centres: int = 200,
                          seed: int = 0) -> np.ndarray:
    """Descriptors in a clustered, realistic layout (not uniform noise), unit norm."""
    rng = np.random.default_rng(seed)
    centres = rng.normal(size=(n_centres, dim))
    labels = rng.integers(0, n_centres, n)
    x = centres[labels] + 0.35 * rng.normal(size=(n, dim))
    return (x / np.linalg.norm(x, axis=1, keepdims=True)).astype(np.float32)
