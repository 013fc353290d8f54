"""The coarse step as an object: clusters route queries, or (no-op) everything is searched."""

from __future__ import annotations

from typing import Any

import numpy as np

from seqlpd.assembly import SearchPolicy
from seqlpd.core.clusterer import Clusterer
from seqlpd.matching.coarse_to_fine import CoarseToFineIndex
from seqlpd.matching.nearest import nearest_candidates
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
    """Each query's ``top_k`` nearest allowed entries, widened by ``spread`` rows."""

    clusters: ClusterResult | None = None

    def __init__(self, top_k: int, spread: int) -> None:
        self.top_k, self.spread = top_k, spread
        self.db = np.zeros((0, 0), np.float32)
        self.sq = np.zeros(0, np.float32)

    def build(self, descriptors: np.ndarray, clusters: ClusterResult | None = None) -> None:
        """Keep the descriptors and their squared norms."""
        self.db = np.ascontiguousarray(descriptors, dtype=np.float32)
        self.sq = np.einsum("ij,ij->i", self.db, self.db)

    def candidates(self, query: np.ndarray, limit: int) -> np.ndarray | None:
        """The nearest entries below ``limit``."""
        return nearest_candidates(self.db, query, limit, self.top_k, self.spread, self.sq)


def make_search(policy: SearchPolicy, clusterer: Clusterer[Any] | None
                ) -> ExhaustiveSearch | CoarseToFineSearch | NearestSearch:
    """The search strategy the assembly decided on."""
    if policy.nearest:
        return NearestSearch(policy.top_k, policy.spread)
    if not policy.coarse_to_fine or clusterer is None:
        return ExhaustiveSearch()
    return CoarseToFineSearch(clusterer, policy.top_clusters)
