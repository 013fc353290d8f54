"""Odometry for ``seqlpd slam``: where :class:`~seqlpd.slam.kiss.KissOdometry` runs.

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

from seqlpd.errors import SeqlpdError
from seqlpd.slam.kiss import KissOdometry
from seqlpd.slam.odometry_worker import VALUE, check_scan, read_exact, write_scan

logger = logging.getLogger(__name__)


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
        self._queue.append(check_scan(points))

    def pose(self) -> np.ndarray:
        """Register the oldest queued scan and return its pose."""
        if not self._queue:
            raise SeqlpdError("odometry: pose() asked for with no scan submitted")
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
    traceback is raised here. ``retain_heap`` keeps the child's freed memory in its heap
    (:mod:`seqlpd.slam.heap`).
    """

    def __init__(self, *, retain_heap: bool = True, **kiss: Any) -> None:
        KissOdometry(**kiss)  # fail here, by name, when KISS-ICP is missing or refuses a setting
        # the child's stderr, read when it fails: never a pipe that could fill and stall it
        self._log = tempfile.TemporaryFile()  # noqa: SIM115 - closed by close()
        self._proc = subprocess.Popen(
            [sys.executable, "-m", "seqlpd.slam.odometry_worker",
             json.dumps({**kiss, "retain_heap": retain_heap})],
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


def make_odometry(*, process: bool, retain_heap: bool = True, **kiss: Any
                  ) -> InlineOdometry | OdometryProcess:
    """The odometry ``seqlpd slam`` runs: in a child process unless ``process`` is False
    (inline, it shares the caller's heap and its settings)."""
    return OdometryProcess(retain_heap=retain_heap, **kiss) if process else InlineOdometry(**kiss)
