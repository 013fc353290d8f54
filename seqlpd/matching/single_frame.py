"""The single-frame baseline: nearest neighbours of the newest descriptor."""

from __future__ import annotations

import numpy as np
from pydantic import Field

from seqlpd.core.clusterer import check_descriptors
from seqlpd.core.component import Params
from seqlpd.core.matcher import Matcher
from seqlpd.matching.common import allowed_limit, check_query, restrict
from seqlpd.types import Candidate, MatchResult


class SingleFrameParams(Params):
    """Parameters of :class:`SingleFrame`."""

    exclude_recent: int = Field(50, ge=0, description="the newest frames a query may not match")


class SingleFrame(Matcher):
    """Nearest neighbours of the query's newest descriptor, through a ``cKDTree``.

    Restricted candidate sets (the fine step of coarse-to-fine search) are ranked by a direct
    vectorised distance instead, which is exact and faster than a tree on a small subset.
    """

    name = "single_frame"
    Params = SingleFrameParams
    params: SingleFrameParams

    def fit(self, database: np.ndarray) -> None:
        """Index the database with a KD-tree."""
        from scipy.spatial import cKDTree

        self.db = check_descriptors(database, who=self.name) if len(database) else \
            np.zeros((0, 0), np.float32)
        self.tree = cKDTree(self.db) if len(self.db) else None

    def match(self, query: np.ndarray, *, query_index: int | None = None,
              candidates: np.ndarray | None = None, k: int = 1) -> MatchResult:
        """Rank allowed database entries by L2 distance to the newest query descriptor."""
        if self.tree is None:
            return MatchResult(query_index if query_index is not None else -1, (), -np.inf)
        q = check_query(query, dim=self.db.shape[1], who=self.name)[-1]
        limit = allowed_limit(len(self.db), query_index, self.params.exclude_recent)
        cand = restrict(candidates, limit)
        if cand is not None:
            d = np.linalg.norm(self.db[cand] - q, axis=1)
            order = np.argsort(d, kind="stable")[:k]
            idx, dist = cand[order], d[order]
        else:
            idx, dist = self._tree_query(q, limit, k)
        cands = tuple(Candidate(int(i), float(di)) for i, di in zip(idx, dist, strict=True))
        score = -float(dist[0]) if len(dist) else -np.inf
        return MatchResult(query_index if query_index is not None else -1, cands, score)

    def _tree_query(self, q: np.ndarray, limit: int, k: int) -> tuple[np.ndarray, np.ndarray]:
        assert self.tree is not None
        if limit == 0:
            return np.zeros(0, np.int64), np.zeros(0)
        want = min(k, limit)
        n = min(len(self.db), max(8, 2 * want))
        while True:
            dist, idx = self.tree.query(q, k=n)
            dist, idx = np.atleast_1d(dist), np.atleast_1d(idx)
            ok = idx < limit
            if ok.sum() >= want or n >= len(self.db):
                return idx[ok][:want].astype(np.int64), dist[ok][:want]
            n = min(len(self.db), n * 4)
