"""The growing map of the online detector: descriptors, stream ids, timestamps, poses, scans,
and the metres travelled up to each entry (from the poses, for the recent-frame rule)."""

from __future__ import annotations

import numpy as np


class MapState:
    """Append-only arrays with amortised growth; views are valid until the next append."""

    def __init__(self, dim: int, capacity: int = 1024) -> None:
        self.dim = dim
        self._desc = np.empty((capacity, dim), dtype=np.float32)
        self._frame = np.empty(capacity, dtype=np.int64)
        self._ts = np.empty(capacity, dtype=np.float64)  # NaN where unknown
        self._travel = np.empty(capacity, dtype=np.float64)  # NaN once a pose is missing
        self.poses: list[np.ndarray | None] = []
        self.points: list[np.ndarray | None] = []
        self._n = 0

    def __len__(self) -> int:
        return self._n

    @property
    def descriptors(self) -> np.ndarray:
        """``(n, D)`` view of the map's descriptors, in insertion order."""
        return self._desc[:self._n]

    @property
    def frames(self) -> np.ndarray:
        """Stream frame number of each entry."""
        return self._frame[:self._n]

    @property
    def timestamps(self) -> np.ndarray:
        """Seconds of each entry (NaN where the caller gave none)."""
        return self._ts[:self._n]

    @property
    def travelled(self) -> np.ndarray:
        """Metres travelled up to each entry (NaN from the first entry without a pose)."""
        return self._travel[:self._n]

    def frame_of(self, index: int) -> int:
        """Stream frame number of entry ``index``."""
        return int(self._frame[index])

    def append(self, desc: np.ndarray, frame: int, ts: float | None, pose: np.ndarray | None,
               points: np.ndarray | None) -> int:
        """Add one entry and return its index."""
        if self._n == len(self._desc):
            cap = len(self._desc) + max(1024, len(self._desc))
            self._desc, self._frame, self._ts, self._travel = (
                _grown(a, cap, self._n) for a in (self._desc, self._frame, self._ts, self._travel))
        i = self._n
        self._desc[i] = desc
        self._frame[i] = frame
        self._ts[i] = np.nan if ts is None else ts
        self._travel[i] = self.travelled_to(pose)
        self.poses.append(pose)
        self.points.append(points)
        self._n += 1
        return i

    def truncate(self, n: int) -> None:
        """Forget every entry from index ``n`` on (undoing an insert that failed)."""
        if not 0 <= n <= self._n:
            raise ValueError(f"cannot truncate a map of {self._n} entries to {n}")
        self._n = n
        del self.poses[n:]
        del self.points[n:]

    def travelled_to(self, pose: np.ndarray | None) -> float:
        """Metres travelled up to a new entry at ``pose`` (NaN without poses)."""
        if pose is None:
            return float("nan")
        if self._n == 0:
            return 0.0
        prev = self.poses[self._n - 1]
        if prev is None:
            return float("nan")
        return float(self._travel[self._n - 1] + np.linalg.norm(pose[:3, 3] - prev[:3, 3]))


def _grown(a: np.ndarray, capacity: int, n: int) -> np.ndarray:
    """A larger buffer holding ``a``'s first ``n`` rows; the rest is left unwritten, so the
    spare capacity costs address space, not resident memory, until it is filled."""
    out = np.empty((capacity, *a.shape[1:]), dtype=a.dtype)
    out[:n] = a[:n]
    return out
