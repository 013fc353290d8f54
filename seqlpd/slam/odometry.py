"""Odometry for ``seqlpd slam``: KISS-ICP's registration (PyPI ``kiss-icp``), scan by scan.

KISS-ICP is imported when the odometry is built. Its registration runs on one thread, so the
same scans give the same poses whatever the machine's load (``max_num_threads: 1``).

Both odometries take scans with :meth:`submit` and hand back their poses in the same order
with :meth:`pose`. :class:`InlineOdometry` registers a scan when its pose is asked for;
:class:`OdometryProcess` registers it in a child process as soon as it is submitted, so the
loop can register scan ``i + 1`` while it detects closures on scan ``i``. KISS-ICP holds the
GIL while it registers, which is why a thread would not overlap the two. The child gets xyz
as float64, which is what KISS-ICP registers in either odometry. Each process still
handles its scans strictly in order, so the poses and the closures do not depend on timing.
"""

from __future__ import annotations

import json
import logging
import subprocess
import sys
import tempfile
import time
from collections import deque
from typing import Any, Protocol

import numpy as np

from seqlpd.errors import InputError, SeqlpdError
from seqlpd.slam.odometry_worker import VALUE, read_exact, write_scan

logger = logging.getLogger(__name__)


class KissOdometry:
    """Sensor poses from KISS-ICP (point-to-point ICP against a voxel map, adaptive
    threshold), one :meth:`register` call per scan."""

    def __init__(self, *, max_range: float = 100.0, min_range: float = 0.0,
                 voxel_size: float | None = None, deskew: bool = False) -> None:
        try:
            from kiss_icp.config.parser import KISSConfig
            from kiss_icp.kiss_icp import KissICP
        except ImportError as exc:
            raise InputError("seqlpd slam needs KISS-ICP for odometry: pip install "
                             "'seqlpd[slam]' (PyPI kiss-icp)") from exc
        cfg = KISSConfig(data={"max_range": max_range, "min_range": min_range,
                               "deskew": deskew},
                         registration={"max_num_threads": 1},
                         mapping={"voxel_size": voxel_size or max_range / 100.0})
        self._icp: Any = KissICP(cfg)

    def register(self, points: np.ndarray) -> np.ndarray:
        """Register one ``(N, >=3)`` scan; returns its ``4x4`` sensor-to-world pose."""
        xyz = np.ascontiguousarray(np.asarray(points)[:, :3], dtype=np.float64)
        self._icp.register_frame(xyz, np.zeros(len(xyz)))
        return np.asarray(self._icp.last_pose, dtype=np.float64).copy()


class Odometry(Protocol):
    """Scans in with :meth:`submit`, their poses out with :meth:`pose`, first in first out."""

    #: milliseconds the odometry itself spent on the scan of the last :meth:`pose`
    last_ms: float

    def submit(self, points: np.ndarray) -> None:
        """Queue one scan."""

    def pose(self) -> np.ndarray:
        """The ``4x4`` pose of the oldest queued scan."""

    def close(self) -> None:
        """Release what the odometry holds."""


class InlineOdometry:
    """KISS-ICP in this process: a scan is registered when its pose is asked for."""

    def __init__(self, **kiss: Any) -> None:
        self._odometry = KissOdometry(**kiss)
        self._queue: deque[np.ndarray] = deque()
        self.last_ms = 0.0

    def submit(self, points: np.ndarray) -> None:
        """Queue one scan."""
        self._queue.append(points)

    def pose(self) -> np.ndarray:
        """Register the oldest queued scan and return its pose."""
        t0 = time.perf_counter()
        pose = self._odometry.register(self._queue.popleft())
        self.last_ms = (time.perf_counter() - t0) * 1000.0
        return pose

    def close(self) -> None:
        """Nothing to release."""


class OdometryProcess:
    """KISS-ICP in a child interpreter, so registration overlaps the caller's own work.

    Scans' xyz go to the child (:mod:`seqlpd.slam.odometry_worker`) as soon as they are
    submitted; :meth:`pose` waits for the oldest one's pose. When the child fails, its
    traceback is raised here.
    """

    def __init__(self, **kiss: Any) -> None:
        KissOdometry(**kiss)  # fail here, by name, when KISS-ICP is missing or refuses a setting
        # the child's stderr, read when it fails: never a pipe that could fill and stall it
        self._log = tempfile.TemporaryFile()  # noqa: SIM115 - closed by close()
        self._proc = subprocess.Popen(
            [sys.executable, "-m", "seqlpd.slam.odometry_worker", json.dumps(kiss)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._log)
        self._pending = 0
        self.last_ms = 0.0

    def submit(self, points: np.ndarray) -> None:
        """Send one scan's xyz to the child."""
        assert self._proc.stdin is not None
        try:
            write_scan(self._proc.stdin, points)
        except (BrokenPipeError, OSError) as exc:
            raise self._failure() from exc
        self._pending += 1

    def pose(self) -> np.ndarray:
        """Wait for the pose of the oldest scan sent."""
        if not self._pending:
            raise SeqlpdError("odometry: pose() asked for with no scan submitted")
        assert self._proc.stdout is not None
        record = read_exact(self._proc.stdout, 17 * VALUE.itemsize)
        if record is None:
            raise self._failure()
        self._pending -= 1
        values = np.frombuffer(record, VALUE)
        self.last_ms = float(values[16])
        return values[:16].reshape(4, 4).copy()

    def close(self) -> None:
        """Stop the child and wait for it."""
        for stream in (self._proc.stdin, self._proc.stdout):
            if stream is not None:
                try:
                    stream.close()
                except OSError:
                    logger.debug("odometry process had already closed its pipe")
        try:
            self._proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait()
        self._log.close()

    def _failure(self) -> SeqlpdError:
        self._pending = 0
        code = self._proc.wait()
        self._log.seek(0)
        log = self._log.read().decode(errors="replace").strip()
        return SeqlpdError(f"odometry process failed (exit status {code}):\n{log}")


def make_odometry(*, process: bool, **kiss: Any) -> InlineOdometry | OdometryProcess:
    """The odometry ``seqlpd slam`` runs: in a child process unless ``process`` is False."""
    return OdometryProcess(**kiss) if process else InlineOdometry(**kiss)
