"""What every benchmark script shares: where results go, checking that they can go there, the
line that says what machine a run had, and the median timer.

``benchmarks/results`` is ignored by git, so a fresh clone does not have it. Each script
prepares every path it will write with :func:`prepare_output` right after parsing its
arguments, so that a missing folder is created and an unwritable one fails at once, not after
the benchmark has run. ``--setup-only`` (:func:`add_setup_only`) stops a script there.
"""

from __future__ import annotations

import argparse
import errno
import os
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import overload

RESULTS = Path(__file__).resolve().parent / "results"
"""The default output folder. Scripts read it when ``main`` runs (``_common.RESULTS``), not
when they are imported, so tests can point it elsewhere."""


@overload
def prepare_output(path: Path) -> Path: ...
@overload
def prepare_output(path: None) -> None: ...
def prepare_output(path: Path | None) -> Path | None:
    """Create the folder ``path`` will be written in and check that it can be written there.

    A probe file next to ``path`` is created and removed again; ``path`` itself is left as it
    is. ``None`` (an output the user did not ask for) is returned unchanged.

    Raises:
        SystemExit: naming ``path`` and the reason, when the folder cannot be created or
            written to, when ``path`` is a folder, or when it is an existing read-only file.
    """
    if path is None:
        return None
    path = Path(path)
    probe = path.with_name(path.name + ".probe")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        if path.is_dir():
            raise IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR), str(path))
        if path.exists() and not os.access(path, os.W_OK):
            raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(path))
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        where = f" ({exc.filename})" if exc.filename else ""
        reason = f"{exc.strerror}{where}" if exc.strerror else str(exc)
        raise SystemExit(f"cannot write the output {path}: {reason}") from exc
    return path


def add_setup_only(ap: argparse.ArgumentParser) -> None:
    """Add ``--setup-only``: parse the arguments and prepare the output folder, then exit."""
    ap.add_argument("--setup-only", action="store_true",
                    help="parse the arguments and prepare the output folder, then exit "
                    "without running the benchmark")


def only_setup(doc: str | None, argv: list[str] | None) -> bool:
    """Parse the arguments of a script that takes none but ``--setup-only`` (and writes no
    files); True when it should stop there."""
    ap = argparse.ArgumentParser(description=(doc or "").splitlines()[0])
    add_setup_only(ap)
    return bool(ap.parse_args(argv).setup_only)


def machine(*extras: str) -> str:
    """``machine: N CPUs, <extras>, load average (...)``: what a benchmark's output says of
    the machine it ran on (``extras``: library versions, thread counts)."""
    return ", ".join([f"machine: {os.cpu_count()} CPUs", *extras,
                      f"load average {os.getloadavg()}"])


def median_ms(fn: Callable[[], object], repeats: int, warmup: int = 1) -> float:
    """Median wall time of ``fn`` in milliseconds over ``repeats`` calls, after ``warmup``
    untimed ones."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(times)
