"""The coarse step by nearest neighbours: a query's ``k`` nearest entries (L2, exhaustive
NumPy, which beats a KD-tree at these dimensions), each widened by a few rows so that a
sequence matcher can walk trajectories around them. The sequence search then costs
O(k x window) per query instead of O(map)."""

from __future__ import annotations

import numpy as np


def nearest_candidates(database: np.ndarray, query: np.ndarray, limit: int, k: int,
                       spread: int = 0, sq_norms: np.ndarray | None = None) -> np.ndarray:
    """Sorted indices below ``limit``: the ``k`` entries nearest ``query`` and the ``spread``
    rows on either side of each."""
    if limit <= 0:
        return np.zeros(0, np.int64)
    db = database[:limit]
    sq = np.einsum("ij,ij->i", db, db) if sq_norms is None else sq_norms[:limit]
    d = sq - 2.0 * (db @ np.asarray(query, dtype=db.dtype))
    n = min(k, limit)
    top = np.argpartition(d, n - 1)[:n] if n < limit else np.arange(limit)
    if spread > 0:
        top = (top[:, None] + np.arange(-spread, spread + 1)[None]).ravel()
        top = top[(top >= 0) & (top < limit)]
    return np.unique(top).astype(np.int64)
