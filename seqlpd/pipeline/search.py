"""The coarse step as an object: clusters route queries, or (no-op) everything is searched."""

from __future__ import annotations

from typing import Any

import numpy as np

from seqlpd.assembly import SearchPolicy
from seqlpd.core.clusterer import Clusterer
from seqlpd.matching.coarse_to_fine import CoarseToFineIndex
from seqlpd.matching.nearest import KeyFn, KeyIndex
from seqlpd.types import ClusterResult


class ExhaustiveSearch:
    """No coarse step: the matcher sees every allowed database entry."""

    clusters: ClusterResult | None = None

    def build(self, descriptors: np.ndarray, clusters: ClusterResult | None = None) -> None:
        """Nothing to build."""

    def candidates(self, query: np.ndarray, limit: int) -> np.ndarray | None:
        """None means all entries."""
        return None


class CoarseToFineSearch:
    """Clusters the map and routes each query to its nearest super keyframes' clusters."""

    def __init__(self, clusterer: Clusterer[Any], top_clusters: int) -> None:
        self.clusterer = clusterer
        self.top_clusters = top_clusters
        self.clusters: ClusterResult | None = None
        self.index: CoarseToFineIndex | None = None

    def build(self, descriptors: np.ndarray, clusters: ClusterResult | None = None) -> None:
        """Cluster the descriptors (or take ``clusters``, made earlier from the same
        descriptors) and index each cluster."""
        if clusters is not None and len(clusters.labels) != len(descriptors):
            raise ValueError(f"precomputed clusters label {len(clusters.labels)} descriptors, "
                             f"got {len(descriptors)}")
        self.clusters = clusters if clusters is not None else self.clusterer.fit(descriptors)
        self.index = CoarseToFineIndex(descriptors, self.clusters, top_clusters=self.top_clusters)

    def candidates(self, query: np.ndarray, limit: int) -> np.ndarray | None:
        """Members of the chosen clusters (the matcher drops those at or past ``limit``)."""
        assert self.index is not None, "index the map first: CoarseToFineSearch.build"
        return self.index.candidates(query)


class NearestSearch:
    """Each query's ``top_k`` nearest allowed entries by the descriptor's coarse key, widened
    by ``spread`` rows."""

    clusters: ClusterResult | None = None

    def __init__(self, top_k: int, spread: int, key_fn: KeyFn | None = None) -> None:
        self.index = KeyIndex(key_fn, top_k, spread)
        self.db = np.zeros((0, 0), np.float32)

    def build(self, descriptors: np.ndarray, clusters: ClusterResult | None = None) -> None:
        """Key every descriptor once."""
        self.db = np.ascontiguousarray(descriptors, dtype=np.float32)
        self.index = KeyIndex(self.index.key_fn, self.index.top_k, self.index.spread)

    def candidates(self, query: np.ndarray, limit: int) -> np.ndarray | None:
        """The nearest entries below ``limit``."""
        return self.index.candidates(self.db, query, limit)


def make_search(policy: SearchPolicy, clusterer: Clusterer[Any] | None,
                key_fn: KeyFn | None = None
                ) -> ExhaustiveSearch | CoarseToFineSearch | NearestSearch:
    """The search strategy the assembly decided on (``key_fn``: the descriptor's coarse key,
    for the ``nearest`` search)."""
    if policy.nearest:
        return NearestSearch(policy.top_k, policy.spread, key_fn)
    if not policy.coarse_to_fine or clusterer is None:
        return ExhaustiveSearch()
    return CoarseToFineSearch(clusterer, policy.top_clusters)
