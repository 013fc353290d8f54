"""Render a whole scene into a KITTI-layout folder, optionally with worker processes."""

from __future__ import annotations

import logging
import multiprocessing as mp
import os
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from seqlpd.sim.scene import Scene, build_scene
from seqlpd.sim.writer import prepare, write_metadata, write_scan

logger = logging.getLogger(__name__)

_SCENE: Scene | None = None  # the scene a forked worker renders from


def _render(i: int) -> np.ndarray:
    assert _SCENE is not None
    return _SCENE.render(i)


def render_all(scene: Scene, workers: int = 1) -> Iterator[tuple[int, np.ndarray]]:
    """Yield ``(index, scan)`` in frame order; frames are independent, so workers give the
    same bytes as one process."""
    global _SCENE
    n = len(scene)
    if workers <= 1 or n < 8 or "fork" not in mp.get_all_start_methods():
        for i in range(n):
            yield i, scene.render(i)
        return
    _SCENE = scene
    try:
        with mp.get_context("fork").Pool(workers) as pool:
            yield from enumerate(pool.imap(_render, range(n), chunksize=4))
    finally:
        _SCENE = None


def simulate(seed: int, frames: int, out: Path, *, route: str = "procedural",
             trajectory: Path | None = None, sensor: str = "vlp16", workers: int | None = None,
             overwrite: bool = False) -> Path:
    """Simulate a drive and write it to ``out`` in the KITTI odometry layout; returns ``out``.

    ``frames`` = 0 renders the whole demo route or trajectory. ``workers`` defaults to the CPU
    count (at most 4); the output is byte-identical for any worker count.
    """
    out = Path(out)
    t0 = time.perf_counter()
    scene = build_scene(seed, frames, route, trajectory, sensor)
    t_world = time.perf_counter() - t0
    prepare(out, overwrite=overwrite)
    nw = min(os.cpu_count() or 1, 4) if workers is None else workers
    n_pts = 0
    for i, pts in render_all(scene, nw):
        write_scan(out, i, pts)
        n_pts += len(pts)
    write_metadata(out, scene.poses, scene.times, scene.tr, scene.meta)
    dt = time.perf_counter() - t0
    logger.info("simulated %d %s frames (%s route, seed %d) into %s in %.1f s (world %.1f s), "
                "%.0f points per scan", len(scene), sensor, scene.meta["route"], seed, out, dt,
                t_world, n_pts / max(len(scene), 1))
    return out
