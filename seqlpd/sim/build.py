"""Render a whole scene into a KITTI-layout folder, optionally with worker processes."""

from __future__ import annotations

import logging
import multiprocessing as mp
import os
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from seqlpd.errors import InputError
from seqlpd.sim.scene import Scene, build_scene
from seqlpd.sim.writer import prepare, write_metadata, write_scan

logger = logging.getLogger(__name__)

_SCENE: Scene | None = None  # the scene a forked worker renders from


def _render(i: int) -> np.ndarray:
    assert _SCENE is not None
    return _SCENE.render(i)


def render_all(scene: Scene, workers: int = 1,
               stride: int = 1) -> Iterator[tuple[int, np.ndarray]]:
    """Yield ``(k, scan of frame k * stride)`` in frame order; frames are independent, so
    workers, and strides, give the same bytes for a frame as one process rendering all."""
    global _SCENE
    frames = range(0, len(scene), stride)
    if workers <= 1 or len(frames) < 8 or "fork" not in mp.get_all_start_methods():
        for k, i in enumerate(frames):
            yield k, scene.render(i)
        return
    _SCENE = scene
    try:
        with mp.get_context("fork").Pool(workers) as pool:
            yield from enumerate(pool.imap(_render, frames, chunksize=4))
    finally:
        _SCENE = None


def simulate(seed: int, frames: int, out: Path, *, route: str = "procedural",
             trajectory: Path | None = None, sensor: str = "vlp16", workers: int | None = None,
             overwrite: bool = False, stride: int = 1) -> Path:
    """Simulate a drive and write it to ``out`` in the KITTI odometry layout; returns ``out``.

    ``frames`` = 0 renders the whole demo route or trajectory. ``stride`` > 1 renders and
    writes only every ``stride``-th of those frames (``world.json`` records the stride), the
    same bytes as those frames of the whole drive. ``workers`` defaults to the CPU count (at
    most 4); the output is byte-identical for any worker count.
    """
    if stride < 1:
        raise InputError(f"simulate: stride must be at least 1, got {stride}")
    out = Path(out)
    t0 = time.perf_counter()
    scene = build_scene(seed, frames, route, trajectory, sensor)
    t_world = time.perf_counter() - t0
    prepare(out, overwrite=overwrite)
    nw = min(os.cpu_count() or 1, 4) if workers is None else workers
    n_pts = 0
    n_written = 0
    for k, pts in render_all(scene, nw, stride):
        write_scan(out, k, pts)
        n_pts += len(pts)
        n_written += 1
    meta = scene.meta if stride == 1 else {**scene.meta, "stride": stride}
    write_metadata(out, scene.poses[::stride], scene.times[::stride], scene.tr, meta)
    dt = time.perf_counter() - t0
    logger.info("simulated %d %s frames (%s route, seed %d, stride %d) into %s in %.1f s "
                "(world %.1f s), %.0f points per scan", n_written, sensor, scene.meta["route"],
                seed, stride, out, dt, t_world, n_pts / max(n_written, 1))
    return out
