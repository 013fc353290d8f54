"""Per-column reductions of point arrays, done one column at a time.

NumPy (2.4 here) reduces an ``(N, 3)`` C-ordered array along axis 0 many times slower than
it reduces each of its three strided columns: ``points.min(axis=0)`` took 0.62 ms against
0.035 ms column by column on an 18,516-point VLP-16 scan, and 3.6 against 0.17 ms on a
108,318-point HDL-64 scan (``python benchmarks/bench_columns.py``, 2 CPUs, idle), and scans
go through such bounds several times per frame. Minimum and maximum are exact either
way, so these give the same values as the axis-0 reductions.
"""

from __future__ import annotations

import numpy as np


def column_min(points: np.ndarray) -> np.ndarray:
    """``points.min(axis=0)`` of a 2-D array, the same values."""
    a = np.asarray(points)
    return np.array([a[:, c].min() for c in range(a.shape[1])], dtype=a.dtype)


def column_max(points: np.ndarray) -> np.ndarray:
    """``points.max(axis=0)`` of a 2-D array, the same values."""
    a = np.asarray(points)
    return np.array([a[:, c].max() for c in range(a.shape[1])], dtype=a.dtype)


def column_bounds(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(points.min(axis=0), points.max(axis=0))`` of a 2-D array, the same values."""
    return column_min(points), column_max(points)
