"""Training tuples (query, positives, negatives, other negative) and hard-negative mining."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from seqlpd.data.groundtruth import TrainingTuples
from seqlpd.errors import InputError


@dataclass(frozen=True)
class Tuple:
    """Indices into the training set of one tuple."""

    query: int
    positives: np.ndarray
    negatives: np.ndarray
    other: int


class TupleSampler:
    """Draws PointNetVLAD tuples: ``positives`` positives, ``negatives`` negatives.

    With embeddings set by :meth:`set_embeddings`, ``hard`` of the negatives are the query's
    nearest negatives in descriptor space (hard-negative mining), the rest random. The
    other negative is a negative of the query that is a positive of no chosen negative.
    """

    def __init__(self, tuples: TrainingTuples, positives: int = 2, negatives: int = 18,
                 hard: int = 0, seed: int = 0) -> None:
        if hard > negatives:
            raise InputError(f"hard_negatives ({hard}) cannot exceed negatives ({negatives})")
        self.t, self.n_pos, self.n_neg, self.hard = tuples, positives, negatives, hard
        self.rng = np.random.default_rng(seed)
        self.embeddings: np.ndarray | None = None
        self.queries = np.array([i for i in range(tuples.n)
                                 if tuples.positives[i].size >= 1
                                 and tuples.n - tuples.non_negatives[i].size > negatives])
        if self.queries.size == 0:
            raise InputError(f"no training query has a positive and more than {negatives} "
                             f"negatives; use more places/worlds or fewer negatives")

    def set_embeddings(self, embeddings: np.ndarray) -> None:
        """Cache descriptors of every training cloud for hard-negative mining."""
        self.embeddings = np.asarray(embeddings, dtype=np.float32)

    def sample(self, query: int) -> Tuple:
        """One tuple for ``query``; positives are drawn with replacement if there are too few."""
        t, rng = self.t, self.rng
        pos = t.positives[query]
        pos = rng.choice(pos, self.n_pos, replace=pos.size < self.n_pos)
        cand = t.negatives(query)
        hard = np.empty(0, dtype=np.int64)
        if self.hard and self.embeddings is not None:
            d = ((self.embeddings[cand] - self.embeddings[query]) ** 2).sum(axis=1)
            hard = cand[np.argsort(d)[: self.hard]]
        rest = np.setdiff1d(cand, hard)
        neg = np.concatenate([hard, rng.choice(rest, self.n_neg - hard.size, replace=False)])
        taken = np.zeros(t.n, dtype=bool)
        taken[t.non_negatives[query]] = True
        for n in neg:
            taken[t.positives[n]] = True
        taken[neg] = True
        others = np.flatnonzero(~taken)
        if others.size == 0:
            raise InputError(f"query {query}: no 'other negative' left outside the positives "
                             f"of its negatives; use more places or fewer negatives")
        return Tuple(query, pos, neg.astype(np.int64), int(rng.choice(others)))

