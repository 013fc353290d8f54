"""Plain data types that carry frames, candidates and results between stages."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Frame:
    """One LiDAR scan (or submap) of a sequence.

    ``points`` is ``(N, 3)`` or ``(N, 4)`` float32 in the sensor frame (x, y, z[, intensity]).
    ``pose`` is the 4x4 sensor-to-world transform when the dataset knows it.
    """

    index: int
    points: np.ndarray
    timestamp: float | None = None
    pose: np.ndarray | None = None


@dataclass(frozen=True)
class Candidate:
    """A database entry proposed as a match for a query; lower ``distance`` is better."""

    index: int
    distance: float
    reverse: bool = False
    """True when the match was found along a trajectory driven in the opposite direction."""


@dataclass(frozen=True)
class MatchResult:
    """Ranked candidates for one query, best first, plus the decision score.

    ``score`` is a confidence: higher means more likely a true loop. It is what the
    precision-recall curve thresholds.
    """

    query: int
    candidates: tuple[Candidate, ...]
    score: float

    @property
    def best(self) -> Candidate | None:
        """The top candidate, or None when the database had nothing to offer."""
        return self.candidates[0] if self.candidates else None


@dataclass(frozen=True)
class ClusterResult:
    """Output of a clusterer.

    ``labels[i]`` is the cluster of descriptor ``i``; ``centres`` is ``(K, D)``;
    ``super_keyframes[k]`` is the index of the member of cluster ``k`` nearest its centre.
    ``info`` explains choices such as the K picked by the elbow method.
    """

    labels: np.ndarray
    centres: np.ndarray
    super_keyframes: np.ndarray
    info: dict[str, object] = field(default_factory=dict)

    @property
    def n_clusters(self) -> int:
        """Number of clusters K."""
        return int(self.centres.shape[0])

    def members(self, k: int) -> np.ndarray:
        """Indices of the descriptors in cluster ``k``."""
        return np.flatnonzero(self.labels == k)


@dataclass(frozen=True)
class Closure:
    """An accepted (or rejected) loop-closure decision between two frames.

    ``relative_pose`` maps points of the query scan into the match scan's frame, once
    verified; it is None when no verifier ran.
    """

    query: int
    match: int
    score: float
    accepted: bool
    reverse: bool = False
    relative_pose: np.ndarray | None = None
    fitness: float | None = None
    """The verifier's fitness (inlier ratio) for verified closures."""
