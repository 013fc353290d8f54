"""Simulated sequences built once in the user cache, atomically.

The cache folder is ``$SEQLPD_CACHE``, else ``$XDG_CACHE_HOME/seqlpd``, else
``~/.cache/seqlpd``. A sequence is written to a temporary folder beside its final place and
renamed when complete, so an interrupted build is never picked up.

A drive read every ``stride``-th scan is built with only those scans (a third of the
rendering at stride 3), unless the whole drive is cached already, which serves every stride.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

from seqlpd.errors import ConfigError, available, did_you_mean

logger = logging.getLogger(__name__)

#: named sequences: the demo drive used by ``seqlpd demo`` and the quick tests
PRESETS: dict[str, dict[str, Any]] = {
    "demo": {"seed": 0, "frames": 0, "route": "demo"},
    "tiny": {"seed": 1, "frames": 20, "route": "procedural"},
}


def cache_root() -> Path:
    """The folder holding cached sequences (created on demand)."""
    env = os.environ.get("SEQLPD_CACHE")
    if env:
        return Path(env).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
    return base / "seqlpd"


def sequence_key(seed: int, frames: int, route: str, trajectory: Path | None,
                 sensor: str, stride: int = 1) -> str:
    """A folder name that changes whenever the output would (incl. the simulator version)."""
    from seqlpd.sim.scene import SIM_VERSION

    spec: dict[str, Any] = {"v": SIM_VERSION, "seed": seed, "frames": frames, "route": route,
                            "sensor": sensor, "trajectory": None}
    if stride != 1:  # stride 1 keeps the keys of the caches built before strides existed
        spec["stride"] = stride
    if trajectory is not None:
        tpath = Path(trajectory)
        if not tpath.is_file():
            from seqlpd.errors import DataError

            raise DataError(f"{tpath}: trajectory file not found")
        spec["trajectory"] = hashlib.sha256(tpath.read_bytes()).hexdigest()
        route = "kitti"
    digest = hashlib.sha256(json.dumps(spec, sort_keys=True).encode()).hexdigest()[:12]
    step = "" if stride == 1 else f"-x{stride}"
    return f"{route}-s{seed}-n{frames}-{sensor}{step}-{digest}"


def stored_stride(folder: Path) -> int:
    """The stride a cached sequence was built with (``world.json``; 1: every scan)."""
    meta = json.loads((Path(folder) / "world.json").read_text())
    return int(meta.get("stride", 1))


def cached_sequence(name: str | None = None, *, seed: int = 0, frames: int = 0,
                    route: str = "procedural", trajectory: Path | str | None = None,
                    sensor: str = "vlp16", workers: int | None = None,
                    stride: int = 1) -> Path:
    """Folder of the simulated sequence ``name`` (a preset) or of the given parameters.

    Built on first use; later calls return the cached folder at once. With ``stride`` > 1
    the folder holds the whole drive if that is cached, else only every ``stride``-th scan
    (built so on first use); :func:`stored_stride` says which.
    """
    if stride < 1:
        raise ConfigError(f"stride must be at least 1, got {stride}", key="stride")
    if name is not None:
        if name not in PRESETS:
            raise ConfigError(f"unknown simulated sequence {name!r}"
                              f"{did_you_mean(name, PRESETS)}; {available(PRESETS)}", key="name")
        p = PRESETS[name]
        seed, frames, route = int(p["seed"]), int(p["frames"]), str(p["route"])
    traj = Path(trajectory).expanduser().resolve() if trajectory is not None else None
    root = cache_root()
    whole = root / sequence_key(seed, frames, route, traj, sensor)
    final = root / sequence_key(seed, frames, route, traj, sensor, stride)
    for folder in (whole, final):
        if (folder / "world.json").is_file():
            return folder
    root.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".tmp-", dir=root))
    try:
        from seqlpd.sim.build import simulate

        logger.info("building simulated sequence %s (first use)", final.name)
        simulate(seed, frames, tmp, route=route, trajectory=traj, sensor=sensor,
                 workers=workers, overwrite=True, stride=stride)
        try:
            os.rename(tmp, final)
        except OSError:
            if not (final / "world.json").is_file():
                raise
            # another process finished the same sequence first; theirs is identical
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return final
