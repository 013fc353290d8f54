"""Keep freed memory in the process's heap while ``seqlpd slam`` runs.

Each scan allocates and frees arrays of megabytes: the scan itself, the bytes sent to the
odometry process, Scan Context's per-point bins, the stored points' voxels. glibc's malloc
hands large freed blocks back to the kernel (it unmaps those above its mmap threshold and
trims the heap's top), so the next scan's arrays fault their pages in again, and in a
virtual machine each fault is dear: the kernel's time, and the registration's beside the
detector, both fell when the memory stayed (``benchmarks/bench_heap.py``, figures in
docs/slam.md). The numbers computed do not change, only where the memory comes from.

:func:`retained_heap` raises the mmap threshold to glibc's largest and stops the heap's top
being trimmed, for the block (the loop and the odometry process each hold it); on leaving it
sets the trim threshold back to twice the mmap threshold, as glibc's own adjustment does,
and hands the freed memory back. Elsewhere than glibc it does nothing.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
import logging
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

logger = logging.getLogger(__name__)

# mallopt parameters, from glibc's malloc.h
_M_TRIM_THRESHOLD, _M_TOP_PAD, _M_MMAP_THRESHOLD = -1, -2, -3
#: blocks up to this size come from the heap: glibc's largest mmap threshold on 64 bits
RETAINED_MMAP_THRESHOLD = 32 * 1024 * 1024
#: the heap's top is trimmed only once this much lies free there
RETAINED_TRIM_THRESHOLD = 1 << 30
#: the heap grows by this much beyond each request, so it grows rarely
RETAINED_TOP_PAD = 64 * 1024 * 1024
#: the settings left on leaving: where glibc's own dynamic thresholds end up once a block of
#: 32 MiB has been freed (setting any of them by hand ends that adjustment for good, so its
#: starting values, 128 KiB, would leave every later large array to be faulted in anew)
_AFTER = {_M_MMAP_THRESHOLD: RETAINED_MMAP_THRESHOLD,
          _M_TRIM_THRESHOLD: 2 * RETAINED_MMAP_THRESHOLD, _M_TOP_PAD: 0}
_RETAINED = {_M_MMAP_THRESHOLD: RETAINED_MMAP_THRESHOLD,
             _M_TRIM_THRESHOLD: RETAINED_TRIM_THRESHOLD, _M_TOP_PAD: RETAINED_TOP_PAD}


@functools.cache
def _glibc() -> Any:
    if not sys.platform.startswith("linux"):
        return None
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name or "libc.so.6")
        libc.gnu_get_libc_version  # noqa: B018 - present in glibc only (not musl)
        libc.mallopt  # noqa: B018
    except (OSError, AttributeError):
        return None
    return libc


def _set(libc: Any, settings: dict[int, int]) -> bool:
    return all(libc.mallopt(key, value) == 1 for key, value in settings.items())


@contextmanager
def retained_heap(enabled: bool = True) -> Iterator[bool]:
    """Freed memory stays in the heap for the block; yields whether glibc took the settings
    (False, changing nothing, when not ``enabled``)."""
    if not enabled:
        yield False
        return
    libc = _glibc()
    if libc is None:
        logger.debug("retained_heap: not glibc, the allocator keeps its settings")
        yield False
        return
    took = _set(libc, _RETAINED)
    if not took:
        logger.debug("retained_heap: glibc refused a mallopt setting")
    try:
        yield took
    finally:
        _set(libc, _AFTER)
        libc.malloc_trim(0)
