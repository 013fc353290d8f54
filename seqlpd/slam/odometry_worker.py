"""The child process of :class:`~seqlpd.slam.odometry.OdometryProcess`:
``python -m seqlpd.slam.odometry_worker '<KISS settings as JSON>'``, with
``"retain_heap": false`` among them to leave glibc's allocator as it is
(:mod:`seqlpd.slam.heap`).

It reads scans from stdin and writes one pose per scan to stdout, in order. A scan is two
little-endian ``uint64``, its row count and its bytes per value (4 or 8), followed by that
many xyz rows of little-endian ``float32`` or ``float64``: a float32 scan travels as float32,
half the bytes, and is widened in the child, which is exact. A pose is 17 ``float64``: the
4x4 sensor-to-world pose, row-major, then the registration's milliseconds.
End of input ends the process. An error goes to stderr with its traceback, and the process
exits with status 1. A separate interpreter (not ``multiprocessing``) so that the caller's
script is never imported a second time.
"""

from __future__ import annotations

import json
import sys
import time
from typing import IO, Any

import numpy as np

from seqlpd.errors import InputError
from seqlpd.slam.heap import retained_heap
from seqlpd.slam.kiss import KissOdometry

HEADER = np.dtype("<u8")
VALUE = np.dtype("<f8")
#: how a scan's coordinates travel, by bytes per value
WIRE: dict[int, np.dtype[Any]] = {4: np.dtype("<f4"), 8: np.dtype("<f8")}


def check_scan(points: np.ndarray) -> np.ndarray:
    """``points`` as an array, refused by shape unless it is ``(N, >=3)``."""
    arr = np.asarray(points)
    if arr.ndim != 2 or arr.shape[1] < 3:
        raise InputError(f"odometry: a scan must be (N, >=3) points, got shape {arr.shape}")
    return arr


def write_scan(stream: IO[bytes], points: np.ndarray) -> None:
    """Send one scan's xyz (the first three columns of ``points``): as float32 when the scan
    is float32, else as float64, the precision KISS-ICP registers in."""
    arr = check_scan(points)
    wire = WIRE[4] if arr.dtype == np.float32 else WIRE[8]
    xyz = np.ascontiguousarray(arr[:, :3], dtype=wire)
    stream.write(np.array([len(xyz), wire.itemsize], HEADER).tobytes())
    stream.write(xyz.data)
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
    while (head := read_exact(inp, 2 * HEADER.itemsize)) is not None:
        n, size = (int(v) for v in np.frombuffer(head, HEADER))
        if size not in WIRE:
            raise InputError(f"odometry worker: a scan's values must be 4 or 8 bytes, got {size}")
        body = read_exact(inp, n * 3 * size) if n else b""
        if body is None:
            raise EOFError(f"stream ended before the {n} points of a scan")
        t0 = time.perf_counter()
        pose = odometry.register(np.frombuffer(body, WIRE[size]).reshape(n, 3).astype(VALUE))
        ms = (time.perf_counter() - t0) * 1000.0
        out.write(np.append(pose.ravel(), ms).astype(VALUE).tobytes())
        out.flush()


def main(argv: list[str]) -> None:
    """``argv[0]``: the KISS settings as JSON, with ``retain_heap`` (bool) beside them."""
    settings = json.loads(argv[0])
    with retained_heap(bool(settings.pop("retain_heap", True))):
        serve(settings, sys.stdin.buffer, sys.stdout.buffer)


if __name__ == "__main__":
    main(sys.argv[1:])
