"""The coarse step by nearest neighbours: a query's ``k`` nearest entries (L2 on the
descriptor's coarse key, exhaustive NumPy, which beats a KD-tree at these dimensions), each
widened by a few rows so that a sequence matcher can walk trajectories around them. The
sequence search then costs O(k x window) per query instead of O(map)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from seqlpd.core.descriptor import DescriptorExtractor

KeyFn = Callable[[np.ndarray], np.ndarray]


def coarse_key(descriptor: DescriptorExtractor[Any]) -> KeyFn | None:
    """The descriptor's own coarse key, or None when its keys are the descriptors."""
    return descriptor.key if descriptor.has_key else None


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


class KeyIndex:
    """Coarse keys of a growing map and their squared norms, kept in step with it.

    ``key_fn`` maps descriptors to keys (``None``: the descriptors are their own keys, and
    only the norms are stored). The index follows the map by length, and only up to the
    query's ``limit``: rows that became matchable since the last query are keyed then, each
    once. The query's own frame and the recent ones past the limit are never keyed, so an
    insert that is rolled back (and its row then replaced) leaves no stale key behind.
    """

    def __init__(self, key_fn: KeyFn | None, top_k: int, spread: int) -> None:
        self.key_fn, self.top_k, self.spread = key_fn, top_k, spread
        self._keys: np.ndarray | None = None
        self._sq = np.zeros(0, np.float32)
        self._n = 0

    def _sync(self, descriptors: np.ndarray) -> np.ndarray:
        n = len(descriptors)
        if n > self._n:
            new = np.asarray(descriptors[self._n:n], dtype=np.float32)
            keys = new if self.key_fn is None else np.asarray(self.key_fn(new), np.float32)
            if n > len(self._sq):  # grow geometrically: amortised O(1) per added row
                cap = max(n, 2 * len(self._sq), 1024)
                sq = np.empty(cap, np.float32)
                sq[:self._n] = self._sq[:self._n]
                self._sq = sq
                if self.key_fn is not None:
                    grown = np.empty((cap, keys.shape[1]), np.float32)
                    if self._keys is not None:
                        grown[:self._n] = self._keys[:self._n]
                    self._keys = grown
            if self.key_fn is not None:
                assert self._keys is not None
                self._keys[self._n:n] = keys
            self._sq[self._n:n] = np.einsum("ij,ij->i", keys, keys)
        self._n = n
        if self.key_fn is None:
            return np.asarray(descriptors, dtype=np.float32)
        return np.zeros((0, 0), np.float32) if self._keys is None else self._keys[:n]

    def candidates(self, descriptors: np.ndarray, query: np.ndarray, limit: int) -> np.ndarray:
        """Sorted indices below ``limit`` near the ``(D,)`` query's key, from a map whose
        first rows are the ones seen before (``descriptors``, ``(N, D)``)."""
        keys = self._sync(descriptors[:max(limit, 0)])
        q = np.asarray(query, np.float32)[None]
        qk = q[0] if self.key_fn is None else np.asarray(self.key_fn(q), np.float32)[0]
        return nearest_candidates(keys, qk, limit, self.top_k, self.spread, self._sq[:self._n])
