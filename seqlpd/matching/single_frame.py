"""The single-frame baseline: nearest neighbours of the newest descriptor."""

from __future__ import annotations

import numpy as np
from pydantic import Field

from seqlpd.core.component import Params
from seqlpd.core.matcher import Matcher
from seqlpd.types import Candidate


class SingleFrameParams(Params):
    """Parameters of :class:`SingleFrame`."""

    exclude_recent: int = Field(50, ge=0, description="the newest frames a query may not match")


class SingleFrame(Matcher[SingleFrameParams]):
    """Nearest neighbours of the query's newest descriptor, through a ``cKDTree``.

    Restricted candidate sets (the fine step of coarse-to-fine search) are ranked by a direct
    vectorised distance instead, which is exact and faster than a tree on a small subset.
    """

    name = "single_frame"

    def _fit(self, database: np.ndarray) -> None:
        """Index the database with a KD-tree."""
        from scipy.spatial import cKDTree

        self.db = database
        self.tree = cKDTree(self.db) if len(self.db) else None

    def _match(self, query: np.ndarray, *, limit: int, candidates: np.ndarray | None,
               k: int) -> tuple[tuple[Candidate, ...], float]:
        """Rank allowed database entries by L2 distance to the newest query descriptor."""
        q = query[-1]
        if self.distance_fn is not None:  # the descriptor's own distance: no tree
            idx = np.arange(limit) if candidates is None else candidates
            d = np.asarray(self.distance_fn(self.db[idx], q[None]))[:, 0]
            order = np.argsort(d, kind="stable")[:k]
            idx, dist = idx[order], d[order]
        elif candidates is not None:
            d = np.linalg.norm(self.db[candidates] - q, axis=1)
            order = np.argsort(d, kind="stable")[:k]
            idx, dist = candidates[order], d[order]
        else:
            idx, dist = self._tree_query(q, limit, k)
        cands = tuple(Candidate(int(i), float(di)) for i, di in zip(idx, dist, strict=True))
        return cands, -float(dist[0]) if len(dist) else -np.inf

    def _tree_query(self, q: np.ndarray, limit: int, k: int) -> tuple[np.ndarray, np.ndarray]:
        assert self.tree is not None
        want = min(k, limit)
        n = min(len(self.db), max(8, 2 * want))
        while True:
            dist, idx = self.tree.query(q, k=n)
            dist, idx = np.atleast_1d(dist), np.atleast_1d(idx)
            ok = idx < limit
            if ok.sum() >= want or n >= len(self.db):
                return idx[ok][:want].astype(np.int64), dist[ok][:want]
            n = min(len(self.db), n * 4)
