"""What a :class:`~seqlpd.online.detector.LoopDetector` is, as plain data.

``LoopDetector.snapshot()`` fills a :class:`DetectorSnapshot` and ``LoopDetector.restore()``
rebuilds a detector from one, so the store (:mod:`seqlpd.online.persist`) reads and writes
this type only and never a detector's attributes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from seqlpd.online.clusters import ClusterState
from seqlpd.online.params import DetectorStats, OnlineClosure


@dataclass(frozen=True)
class MapEntry:
    """One map entry: its stream frame, timestamp, descriptor, pose and kept points."""

    frame: int
    timestamp: float | None
    descriptor: np.ndarray
    pose: np.ndarray | None
    points: np.ndarray | None


@dataclass(frozen=True)
class ClusterSnapshot:
    """The routing state of the incremental clusters, how many clusterings made it, and the
    background job pending when it was taken: (descriptors clustered, map size at which it
    takes effect)."""

    state: ClusterState | None
    n_reclusterings: int
    pending: tuple[int, int] | None = None


@dataclass(frozen=True)
class DetectorSnapshot:
    """Everything needed to continue a stream exactly where it stopped.

    ``blocks`` are the components as config blocks (``descriptor``, ``matcher``,
    ``clusterer``, ``verifier``; None where absent), ``online`` the validated online settings,
    ``config`` the resolved pipeline config the detector was built from (None from
    components).
    """

    map_id: str
    dim: int
    blocks: dict[str, dict[str, Any] | None]
    online: dict[str, Any]
    config: dict[str, Any] | None
    entries: list[MapEntry]
    closures: list[OnlineClosure]
    stats: DetectorStats
    last_timestamp: float | None
    clusters: ClusterSnapshot | None = None
