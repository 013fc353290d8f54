"""The child process of :class:`~seqlpd.slam.odometry.OdometryProcess`:
``python -m seqlpd.slam.odometry_worker '<KISS settings as JSON>'``.

It reads scans from stdin and writes one pose per scan to stdout, in order. A scan is a
little-endian ``uint64`` row count followed by that many ``float64`` xyz rows; a pose is 17
``float64``: the 4x4 sensor-to-world pose, row-major, then the registration's milliseconds.
End of input ends the process. An error goes to stderr with its traceback, and the process
exits with status 1. A separate interpreter (not ``multiprocessing``) so that the caller's
script is never imported a second time.
"""

from __future__ import annotations

import json
import sys
import time
from typing import IO

import numpy as np

from seqlpd.errors import InputError
from seqlpd.slam.kiss import KissOdometry

HEADER = np.dtype("<u8")
VALUE = np.dtype("<f8")


def check_scan(points: np.ndarray) -> np.ndarray:
    """``points`` as an array, refused by shape unless it is ``(N, >=3)``."""
    arr = np.asarray(points)
    if arr.ndim != 2 or arr.shape[1] < 3:
        raise InputError(f"odometry: a scan must be (N, >=3) points, got shape {arr.shape}")
    return arr


def write_scan(stream: IO[bytes], points: np.ndarray) -> None:
    """Send one scan's xyz (the first three columns of ``points``)."""
    xyz = np.ascontiguousarray(check_scan(points)[:, :3], dtype=VALUE)
    stream.write(np.array([len(xyz)], HEADER).tobytes())
    stream.write(xyz.tobytes())
    stream.flush()


def read_exact(stream: IO[bytes], size: int) -> bytes | None:
    """``size`` bytes, or None at end of input (a partial read is an error)."""
    chunks, got = [], 0
    while got < size:
        chunk = stream.read(size - got)
        if not chunk:
            if got:
                raise EOFError(f"stream ended {size - got} bytes short of a {size}-byte record")
            return None
        chunks.append(chunk)
        got += len(chunk)
    return b"".join(chunks)


def serve(settings: dict[str, object], inp: IO[bytes], out: IO[bytes]) -> None:
    """Register every scan read from ``inp`` and write its pose to ``out``."""
    odometry = KissOdometry(**settings)  # type: ignore[arg-type]
    while (head := read_exact(inp, HEADER.itemsize)) is not None:
        n = int(np.frombuffer(head, HEADER)[0])
        body = read_exact(inp, n * 3 * VALUE.itemsize) if n else b""
        if body is None:
            raise EOFError(f"stream ended before the {n} points of a scan")
        t0 = time.perf_counter()
        pose = odometry.register(np.frombuffer(body, VALUE).reshape(n, 3).copy())
        ms = (time.perf_counter() - t0) * 1000.0
        out.write(np.append(pose.ravel(), ms).astype(VALUE).tobytes())
        out.flush()


if __name__ == "__main__":
    serve(json.loads(sys.argv[1]), sys.stdin.buffer, sys.stdout.buffer)
