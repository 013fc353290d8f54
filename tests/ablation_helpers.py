"""A tiny scan-folder dataset with a revisit, and a small sweep over it, for ablation tests."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np


def make_drive(folder: Path, n_lap: int = 30, points: int = 384, seed: int = 0) -> Path:
    """Scans of a random 3D world seen from a square lap driven twice (loops in lap two)."""
    rng = np.random.default_rng(seed)
    world = np.c_[rng.uniform(-30, 70, (6000, 2)), rng.uniform(0, 6, 6000)]
    side = 40.0
    t = np.linspace(0, 4 * side, n_lap, endpoint=False)
    corners = np.array([(0, 0), (side, 0), (side, side), (0, side), (0, 0)], float)
    k = (t // side).astype(int)
    f = (t % side) / side
    lap = corners[k] + f[:, None] * (corners[k + 1] - corners[k])
    xy = np.concatenate([lap, lap])
    folder.mkdir(parents=True, exist_ok=True)
    lines = []
    for i, p in enumerate(xy):
        local = world[np.linalg.norm(world[:, :2] - p, axis=1) < 25.0].copy()
        local[:, :2] -= p
        pick = rng.choice(len(local), points, replace=len(local) < points)
        cloud = local[pick] + rng.normal(0, 0.05, (points, 3))
        np.save(folder / f"{i:06d}.npy", cloud.astype(np.float32))
        pose = np.eye(4)[:3]
        pose[:2, 3] = p
        lines.append(" ".join(f"{v:.6f}" for v in pose.ravel()))
    (folder / "poses.txt").write_text("\n".join(lines) + "\n")
    return folder


def small_sweep(drive: Path, **over: Any) -> dict[str, Any]:
    """Two descriptors x two matchers on one drive: 4 runs, 2 (dataset, descriptor) pairs."""
    sweep: dict[str, Any] = {
        "name": "tiny",
        "base": {"descriptor": {"type": "m2dp"},
                 "clusterer": {"type": "kmeans_elbow", "params": {"k_min": 2, "k_max": 6}},
                 "matcher": {"type": "seqslam", "params": {"ds": 4, "exclude_recent": 10,
                                                           "contrast_window": 0}},
                 "search": {"mode": "coarse_to_fine", "top_clusters": 2},
                 "evaluation": {"radius": 4.0, "min_gap_frames": 10},
                 "runtime": {"plots": False, "progress": False}},
        "datasets": [{"label": "drive", "type": "folder",
                      "params": {"path": str(drive), "poses": str(drive / "poses.txt")}}],
        "axes": {"descriptor": [{"label": "m2dp", "type": "m2dp"},
                                {"label": "m2dp_small", "type": "m2dp",
                                 "params": {"t": 8, "l": 4}}],
                 "matcher": [{"label": "single", "type": "single_frame",
                              "params": {"exclude_recent": 10}}, "seqslam"]},
    }
    sweep.update(over)
    return sweep
