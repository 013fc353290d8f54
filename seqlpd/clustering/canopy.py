"""Canopy clustering (McCallum et al., 2000) with thresholds T1 > T2.

A random remaining point opens a canopy; points within T1 belong to it, and points within
T2 can no longer open one. Each descriptor is then labelled with its nearest canopy, and the
centre is the mean of those members. With ``relative`` the thresholds are fractions of the
median pairwise distance, so the defaults work for descriptors of any scale.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field, model_validator

from seqlpd.core.clusterer import Clusterer
from seqlpd.core.component import Params


class CanopyParams(Params):
    """Parameters of :class:`Canopy`."""

    t1: float = Field(0.9, gt=0, description="loose threshold T1")
    t2: float = Field(0.6, gt=0, description="tight threshold T2 (< T1)")
    relative: bool = Field(True, description="thresholds are fractions of the median distance")
    max_canopies: int = Field(4096, ge=1)
    seed: int = 0

    @model_validator(mode="after")
    def _order(self) -> CanopyParams:
        if not self.t1 > self.t2:
            raise ValueError(f"canopy needs t1 > t2, got t1={self.t1}, t2={self.t2}")
        return self


class Canopy(Clusterer[CanopyParams]):
    """Canopy clustering, the cheaper alternative to K-means++."""

    name = "canopy"

    def _fit(self, descriptors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p = self.params
        rng = np.random.default_rng(p.seed)
        x = descriptors.astype(np.float64)
        scale = 1.0
        if p.relative:
            idx = rng.choice(x.shape[0], size=(min(2000, x.shape[0]), 2))
            scale = float(np.median(np.linalg.norm(x[idx[:, 0]] - x[idx[:, 1]], axis=1))) or 1.0
        t1, t2 = p.t1 * scale, p.t2 * scale
        remaining = np.ones(x.shape[0], dtype=bool)
        seeds: list[int] = []
        while remaining.any() and len(seeds) < p.max_canopies:
            seed = int(rng.choice(np.flatnonzero(remaining)))
            seeds.append(seed)
            d = np.linalg.norm(x - x[seed], axis=1)
            remaining &= d >= t2
        centres = x[seeds]
        sq = (x * x).sum(1)[:, None] - 2 * x @ centres.T + (centres * centres).sum(1)[None]
        labels = np.argmin(sq, axis=1)
        counts = np.bincount(labels, minlength=len(seeds)).astype(np.float64)
        means = np.zeros_like(centres)
        np.add.at(means, labels, x)
        used = counts > 0
        means[used] /= counts[used, None]
        self.info_ = {"k": len(seeds), "t1": t1, "t2": t2,
                                         "reason": f"{len(seeds)} canopies at T1={t1:.4g}, "
                                                   f"T2={t2:.4g}"}
        return labels, means.astype(np.float32)
