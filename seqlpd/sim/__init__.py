"""LiDAR world simulator: procedural worlds, ray-cast VLP-16/HDL-64 scans, KITTI-layout output.

``simulate`` writes a sequence; ``cached_sequence`` builds one once in the user cache.
Submodules import numpy/scipy, so they load only when one of these is called.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any


def simulate(seed: int, frames: int, out: Path, *, route: str = "procedural",
             trajectory: Path | None = None, sensor: str = "vlp16", **kwargs: Any) -> Path:
    """Simulate a drive into ``out`` (KITTI layout); see :func:`seqlpd.sim.build.simulate`."""
    from seqlpd.sim.build import simulate as _simulate

    return _simulate(seed, frames, out, route=route, trajectory=trajectory, sensor=sensor,
                     **kwargs)


def cached_sequence(name: str | None = None, **params: Any) -> Path:
    """The folder of a cached simulated sequence, built on first use; see
    :func:`seqlpd.sim.cache.cached_sequence`."""
    from seqlpd.sim.cache import cached_sequence as _cached

    return _cached(name, **params)


__all__ = ["cached_sequence", "simulate"]
