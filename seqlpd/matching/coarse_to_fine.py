"""SeqLPD's coarse-to-fine index: super keyframes route a query to clusters, whose members
(each cluster with its own ``cKDTree``) become the fine step's candidates."""

from __future__ import annotations

from typing import Any

import numpy as np

from seqlpd.types import ClusterResult


def route_clusters(keys: np.ndarray, query: np.ndarray, top_clusters: int) -> np.ndarray:
    """The ``top_clusters`` clusters whose super keyframes (``keys``, ``(K, D)``) are nearest
    a ``(D,)`` query, nearest first: the coarse step of every search, offline and online."""
    d = np.einsum("ij,ij->i", keys - query, keys - query)
    n = min(top_clusters, d.size)
    top = np.argpartition(d, n - 1)[:n]
    return top[np.argsort(d[top], kind="stable")]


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
        self._packed: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None

    def tree(self, c: int) -> Any:
        """The KD-tree of cluster ``c``, built on first use."""
        if c not in self._trees:
            from scipy.spatial import cKDTree

            self._trees[c] = cKDTree(self.descriptors[self.members[c]])
        return self._trees[c]

    def route(self, query: np.ndarray) -> np.ndarray:
        """Indices of the clusters to search for a ``(D,)`` query, nearest first."""
        return route_clusters(self.keys, query, self.top_clusters)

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

    def _pack(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        # Members of one cluster stored contiguously, so the fine step reads slices of one
        # array instead of gathering rows scattered over the whole map.
        if self._packed is None:
            order = np.concatenate(self.members) if self.members else np.zeros(0, np.int64)
            packed = np.ascontiguousarray(self.descriptors[order], dtype=np.float32)
            sizes = np.array([m.size for m in self.members], np.int64)
            bounds = np.concatenate([[0], np.cumsum(sizes)])
            self._packed = (packed, np.einsum("ij,ij->i", packed, packed), order, bounds)
        return self._packed

    def nearest(self, queries: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Nearest map entry to each ``(B, D)`` query among its routed clusters' members.

        Returns ``(indices, squared distances)``, both ``(B,)``. The work is batched: one
        matrix product routes all queries, and each routed cluster is compared with all the
        queries sent to it at once (the loop runs over clusters, never over queries).
        """
        q = np.atleast_2d(np.asarray(queries, dtype=np.float32))
        packed, sq, order, bounds = self._pack()
        keys = self.keys.astype(np.float32)
        dk = np.einsum("ij,ij->i", keys, keys)[None] - 2 * (q @ keys.T)
        t = min(self.top_clusters, keys.shape[0])
        top = np.argpartition(dk, t - 1, axis=1)[:, :t]
        best_d = np.full(len(q), np.inf, np.float32)
        best_i = np.full(len(q), -1, np.int64)
        qq = np.einsum("ij,ij->i", q, q)
        flat_q = np.repeat(np.arange(len(q)), t)
        flat_c = top.ravel()
        by_c = np.argsort(flat_c, kind="stable")
        cs, starts = np.unique(flat_c[by_c], return_index=True)
        ends = np.append(starts[1:], by_c.size)
        for c, s, e in zip(cs, starts, ends, strict=True):
            lo, hi = bounds[c], bounds[c + 1]
            if hi == lo:
                continue
            qs = flat_q[by_c[s:e]]
            d = sq[lo:hi][None] - 2 * (q[qs] @ packed[lo:hi].T)
            j = np.argmin(d, axis=1)
            dj = d[np.arange(len(qs)), j]
            better = dj < best_d[qs]
            best_d[qs[better]] = dj[better]
            best_i[qs[better]] = order[lo + j[better]]
        return best_i, np.maximum(best_d + qq, 0)
