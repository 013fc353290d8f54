"""The clusterer interface: descriptors in; labels, centres and super keyframes out."""

from __future__ import annotations

from abc import abstractmethod
from typing import ClassVar

import numpy as np

from seqlpd.core.component import Component, P
from seqlpd.errors import InputError
from seqlpd.types import ClusterResult


class Clusterer(Component[P]):
    """Groups map descriptors so a query can be routed to one part of the map.

    Implement :meth:`_fit`; it may record why it chose what it did in ``self.info_`` (a
    plain dict: K, the elbow, the reason), which :meth:`fit` returns as ``ClusterResult.info``.
    Optional capability: :meth:`distance_cap`, the cap D a new descriptor must lie within
    to join a cluster online.
    """

    kind: ClassVar[str] = "clusterer"
    info_: dict[str, object]

    @abstractmethod
    def _fit(self, descriptors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cluster validated ``(N, D)`` float32 descriptors; return ``(labels, centres)``."""

    def fit(self, descriptors: np.ndarray) -> ClusterResult:
        """Cluster descriptors and pick each cluster's super keyframe."""
        x = check_descriptors(descriptors, who=self.name)
        self.info_ = {}
        labels, centres = self._fit(x)
        labels = np.asarray(labels, dtype=np.int64)
        centres = np.asarray(centres, dtype=np.float32)
        labels, centres = drop_empty_clusters(labels, centres)
        return ClusterResult(labels, centres, super_keyframes(x, labels, centres),
                             dict(self.info_))

    def distance_cap(self, descriptors: np.ndarray, result: ClusterResult) -> float:
        """The cap D of ``result`` (a clustering of ``descriptors``): by default the largest
        member-to-centre distance; a clusterer with a configured cap returns that."""
        radius = np.linalg.norm(descriptors - result.centres[result.labels], axis=1)
        return float(radius.max())


def check_descriptors(x: np.ndarray, *, who: str, dim: int | None = None) -> np.ndarray:
    """Validate a non-empty, finite ``(N, D)`` batch and return it as float32."""
    arr = np.asarray(x)
    if arr.ndim != 2 or arr.shape[0] == 0 or arr.shape[1] == 0:
        raise InputError(f"{who}: expected a non-empty (N, D) descriptor batch, got shape "
                         f"{arr.shape}")
    if dim is not None and arr.shape[1] != dim:
        raise InputError(f"{who}: descriptors have dimension {arr.shape[1]}, expected {dim}")
    if not np.isfinite(arr).all():
        rows = np.flatnonzero(~np.isfinite(arr).all(axis=1))
        raise InputError(f"{who}: {rows.size} descriptors contain NaN or inf "
                         f"(first at row {int(rows[0])})")
    return np.ascontiguousarray(arr, dtype=np.float32)


def drop_empty_clusters(labels: np.ndarray, centres: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Renumber clusters so that every one of 0..K-1 has at least one member."""
    used = np.unique(labels)
    if used.size == centres.shape[0]:
        return labels, centres
    remap = np.full(centres.shape[0], -1, dtype=np.int64)
    remap[used] = np.arange(used.size)
    return remap[labels], centres[used]


def super_keyframes(x: np.ndarray, labels: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """Index of the member nearest each centre (vectorised over all points)."""
    d = np.einsum("ij,ij->i", x - centres[labels], x - centres[labels])
    order = np.lexsort((d, labels))
    first = np.r_[True, labels[order][1:] != labels[order][:-1]]
    return order[first].astype(np.int64)
