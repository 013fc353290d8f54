"""Shared helpers of the online-detector tests: a synthetic descriptor stream with loops."""

from __future__ import annotations

from typing import Any

import numpy as np

from seqlpd.online import LoopDetector
from seqlpd.plugins.registry import build
from tests.synthetic import place_descriptors, route_with_loops

#: an M2DP layout whose dimension (p*q + t*l) matches the synthetic descriptors
M2DP_64 = {"p": 4, "q": 8, "t": 4, "l": 8}
DIM = 64
MATCHER = {"ds": 5, "exclude_recent": 30, "contrast_window": 0, "decision": "raw",
           "min_length": 3}


def stream(n_lap: int = 120, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Positions and 64-d descriptors of a drive: a lap, the lap again, the lap reversed."""
    xy = route_with_loops(n_lap=n_lap, spacing=2.0)
    return xy, place_descriptors(xy, dim=DIM, noise=0.1, scale=6.0, seed=seed)


def config(clusters: bool = False) -> dict[str, Any]:
    """A pipeline mapping for the synthetic stream (the dataset block is unused)."""
    cfg: dict[str, Any] = {"name": "online_test", "descriptor": {"type": "m2dp", "params": M2DP_64},
                           "matcher": {"type": "seqslam", "params": MATCHER},
                           "search": {"mode": "exhaustive"}}
    if clusters:
        cfg["clusterer"] = {"type": "kmeans_elbow", "params": {"k_min": 2, "k_max": 8}}
        cfg["search"] = {"mode": "coarse_to_fine", "top_clusters": 2}
    return cfg


def detector(clusters: bool = False, **online: Any) -> LoopDetector:
    """A SeqSLAM detector for the synthetic stream, built from components."""
    clusterer = build("clusterer", "kmeans_elbow", k_min=2, k_max=8) if clusters else None
    online.setdefault("top_clusters", 2)
    return LoopDetector(build("descriptor", "m2dp", **M2DP_64), build("matcher", "seqslam",
                                                                        **MATCHER),
                        clusterer=clusterer, **online)


def feed(det: LoopDetector, desc: np.ndarray, start: int = 0, stop: int | None = None,
         dt: float = 0.1) -> list[Any]:
    """Feed descriptors ``start:stop`` with 10 Hz timestamps; return every closure."""
    out = []
    for i in range(start, len(desc) if stop is None else stop):
        out += det.add_descriptor(desc[i], timestamp=i * dt)
    return out


def as_tuples(closures: list[Any]) -> list[tuple[Any, ...]]:
    """Comparable form of closures."""
    return [(c.query, c.match, round(c.score, 5), c.reverse) for c in closures]
