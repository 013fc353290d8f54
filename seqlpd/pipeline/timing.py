"""Per-stage wall-clock timing, summarised as median and p95 in milliseconds."""

from __future__ import annotations

import time
from collections import defaultdict
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np


class StageTimer:
    """Collects durations per named stage."""

    def __init__(self) -> None:
        self.samples: dict[str, list[float]] = defaultdict(list)

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        """Time the body of a ``with`` block as one sample of ``name``."""
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.samples[name].append((time.perf_counter() - t0) * 1000.0)

    def add(self, name: str, ms: float, count: int = 1) -> None:
        """Record ``count`` samples of ``ms / count`` each (a batch timed as a whole)."""
        self.samples[name].extend([ms / count] * count)

    def summary(self) -> dict[str, dict[str, float]]:
        """``{stage: {median, p95, total, count}}`` in milliseconds."""
        out = {}
        for name, vals in self.samples.items():
            a = np.asarray(vals)
            out[name] = {"median": float(np.median(a)), "p95": float(np.percentile(a, 95)),
                         "total": float(a.sum()), "count": int(a.size)}
        return out
