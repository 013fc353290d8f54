"""Which past frames a query may match: the one rule every path calls.

A loop closes with the past, never with the frames just recorded (they always look alike).
:class:`RecentPolicy` excludes the newest entries by count, by seconds and by metres
travelled; the offline pipeline, the online detector and a matcher used on its own all call
:meth:`RecentPolicy.limit`, so the rule cannot drift between them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from seqlpd.errors import InputError


@dataclass(frozen=True)
class RecentPolicy:
    """Exclude the ``frames`` newest entries (0 allows the query's own entry), and with
    ``seconds`` / ``metres`` also every entry recorded less than that long or far before."""

    frames: int = 0
    seconds: float | None = None
    metres: float | None = None

    def __post_init__(self) -> None:
        if self.frames < 0:
            raise InputError(f"exclude_recent must be >= 0 frames, got {self.frames}")
        for what, v in (("exclude_seconds", self.seconds), ("exclude_metres", self.metres)):
            if v is not None and not (np.isfinite(v) and v >= 0):
                raise InputError(f"{what} must be a finite value >= 0, got {v}")

    @property
    def needs_timestamps(self) -> bool:
        """Whether every entry needs a timestamp."""
        return self.seconds is not None

    @property
    def needs_travelled(self) -> bool:
        """Whether every entry needs its travelled distance (from poses)."""
        return self.metres is not None

    def limit(self, query_index: int | None, n_db: int, *,
              timestamps: np.ndarray | None = None, query_time: float | None = None,
              travelled: np.ndarray | None = None, query_travelled: float | None = None
              ) -> int:
        """How many leading database entries (in stream order) the query may match.

        ``query_index`` is the query's own position in the stream (``None``: a separate
        query set, nothing excluded). ``timestamps`` / ``travelled`` are the entries'
        seconds and metres travelled, non-decreasing; they are needed only when the
        policy sets ``seconds`` / ``metres``.
        """
        if query_index is None:
            return n_db
        if query_index < 0:
            raise InputError(f"query_index must be >= 0, got {query_index}")
        limit = max(0, min(n_db, query_index - self.frames + 1))
        if self.seconds is not None:
            limit = min(limit, _before(timestamps, query_time, self.seconds, "timestamp",
                                       "exclude_seconds"))
        if self.metres is not None:
            limit = min(limit, _before(travelled, query_travelled, self.metres, "pose",
                                       "exclude_metres"))
        return int(limit)


def _before(values: np.ndarray | None, at: float | None, gap: float, what: str,
            key: str) -> int:
    if values is None or at is None or np.isnan(at):
        raise InputError(f"{key} is set, so every frame needs a {what}")
    v = np.asarray(values, dtype=np.float64)
    if np.isnan(v).any():
        raise InputError(f"{key} is set, but {int(np.isnan(v).sum())} map entries have no {what}")
    return int(np.searchsorted(v, at - gap, side="right"))


def travelled_distance(positions: np.ndarray) -> np.ndarray:
    """Metres travelled up to each of ``(N, 3)`` positions (0 at the first)."""
    p = np.asarray(positions, dtype=np.float64)
    if len(p) == 0:
        return np.zeros(0)
    steps = np.linalg.norm(np.diff(p, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(steps)])
