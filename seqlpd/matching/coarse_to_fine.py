"""SeqLPD's coarse-to-fine index: super keyframes route a query to clusters, whose members
(each cluster with its own ``cKDTree``) become the fine step's candidates."""

from __future__ import annotations

from typing import Any

import numpy as np

from seqlpd.types import ClusterResult


class CoarseToFineIndex:
    """Routes a query to the ``top_clusters`` clusters whose super keyframes are nearest.

    ``per_cluster_k`` narrows each chosen cluster to its members nearest the query, found with
    that cluster's KD-tree; ``None`` keeps every member, which is what the sequence matcher
    wants (it walks trajectories around all of a cluster's places).
    """

    def __init__(self, descriptors: np.ndarray, clusters: ClusterResult, *, top_clusters: int = 1,
                 per_cluster_k: int | None = None) -> None:
        self.descriptors = descriptors
        self.clusters = clusters
        self.top_clusters = top_clusters
        self.per_cluster_k = per_cluster_k
        self.keys = descriptors[clusters.super_keyframes]
        order = np.argsort(clusters.labels, kind="stable")
        bounds = np.searchsorted(clusters.labels[order], np.arange(clusters.n_clusters + 1))
        self.members = [order[bounds[c]:bounds[c + 1]] for c in range(clusters.n_clusters)]
        self._trees: dict[int, Any] = {}

    def tree(self, c: int) -> Any:
        """The KD-tree of cluster ``c``, built on first use."""
        if c not in self._trees:
            from scipy.spatial import cKDTree

            self._trees[c] = cKDTree(self.descriptors[self.members[c]])
        return self._trees[c]

    def route(self, query: np.ndarray) -> np.ndarray:
        """Indices of the clusters to search for a ``(D,)`` query, nearest first."""
        d = np.einsum("ij,ij->i", self.keys - query, self.keys - query)
        n = min(self.top_clusters, d.size)
        top = np.argpartition(d, n - 1)[:n]
        return top[np.argsort(d[top])]

    def candidates(self, query: np.ndarray) -> np.ndarray:
        """Database indices the fine step may consider, sorted ascending."""
        parts = []
        for c in self.route(query):
            m = self.members[c]
            if self.per_cluster_k is not None and m.size > self.per_cluster_k:
                _, local = self.tree(int(c)).query(query, k=self.per_cluster_k)
                m = m[np.atleast_1d(local)]
            parts.append(m)
        return np.sort(np.concatenate(parts)) if parts else np.zeros(0, np.int64)
