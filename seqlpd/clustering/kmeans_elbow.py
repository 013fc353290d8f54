"""K-means++ whose K is chosen by the elbow of the distortion curve, with SeqLPD's cap D.

SeqLPD bounds the L2 distance from every descriptor to its centre by D. After the elbow picks
K, any cluster with a member farther than D is split in two (2-means on its members) until the
cap holds or ``max_clusters`` is reached; ``info`` records what happened and why.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np
from pydantic import Field, model_validator

from seqlpd.core.clusterer import Clusterer
from seqlpd.core.component import Params
from seqlpd.types import ClusterResult

logger = logging.getLogger(__name__)


class KMeansElbowParams(Params):
    """Parameters of :class:`KMeansElbow`."""

    k_min: int = Field(2, ge=1, description="smallest K tried by the elbow search")
    k_max: int = Field(40, ge=1, description="largest K tried by the elbow search")
    n_candidates: int = Field(10, ge=2, description="K values evaluated between k_min and k_max")
    max_distance: float | None = Field(None, gt=0, description="the cap D; None disables it")
    max_clusters: int = Field(4096, ge=1)
    elbow_sample: int = Field(5000, ge=10, description="descriptors used to draw the curve")
    k: int | None = Field(None, ge=1, description="use this K and skip the elbow search")
    fit_sample: int | None = Field(None, ge=10, description="fit the final K-means on this "
                                   "many descriptors, then assign all to the nearest centre; "
                                   "None fits on all")
    seed: int = 0

    @model_validator(mode="after")
    def _range(self) -> KMeansElbowParams:
        if self.k_min > self.k_max:
            raise ValueError(f"k_min ({self.k_min}) must not exceed k_max ({self.k_max})")
        return self


def elbow_k(ks: np.ndarray, distortion: np.ndarray) -> int:
    """The K of the curve point farthest below the chord from its first to its last point.

    Both axes are scaled to [0, 1] first, so the choice does not depend on units.
    """
    if ks.size < 3:
        return int(ks[-1])
    x = (ks - ks[0]) / max(ks[-1] - ks[0], 1)
    span = distortion[0] - distortion[-1]
    y = (distortion - distortion[-1]) / span if span > 0 else np.zeros_like(distortion)
    # chord from (0, 1) to (1, 0): distance below it is (1 - x) - y
    return int(ks[int(np.argmax((1 - x) - y))])


def nearest_centre(x: np.ndarray, centres: np.ndarray, chunk: int = 65536) -> np.ndarray:
    """Index of the nearest centre of every row of ``x``, in chunks to bound memory."""
    c = centres.astype(np.float32)
    cc = np.einsum("ij,ij->i", c, c)
    out = np.empty(len(x), np.int64)
    for s in range(0, len(x), chunk):
        out[s:s + chunk] = np.argmin(cc[None] - 2 * (x[s:s + chunk] @ c.T), axis=1)
    return out


class KMeansElbow(Clusterer[KMeansElbowParams]):
    """K-means++ with K chosen by the elbow method and the SeqLPD distance cap D."""

    name = "kmeans_elbow"

    def distance_cap(self, descriptors: np.ndarray, result: ClusterResult) -> float:
        """The configured cap D when set, else the largest member-to-centre distance."""
        if self.params.max_distance is not None:
            return float(self.params.max_distance)
        return super().distance_cap(descriptors, result)

    def _kmeans(self, x: np.ndarray, k: int, seed: int) -> Any:
        from sklearn.cluster import KMeans, MiniBatchKMeans

        if x.shape[0] > 20000:
            return MiniBatchKMeans(n_clusters=k, init="k-means++", random_state=seed,
                                   batch_size=4096, n_init=1).fit(x)
        return KMeans(n_clusters=k, init="k-means++", random_state=seed, n_init=1).fit(x)

    def _fit(self, descriptors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p = self.params
        n = descriptors.shape[0]
        rng = np.random.default_rng(p.seed)
        if p.k is not None:
            k = min(p.k, n)
            ks, distortion = np.array([k]), np.zeros(0)
        else:
            sample = descriptors if n <= p.elbow_sample else descriptors[
                np.sort(rng.choice(n, p.elbow_sample, replace=False))]
            k_hi = min(p.k_max, sample.shape[0])
            k_lo = min(p.k_min, k_hi)
            ks = np.unique(np.round(np.geomspace(k_lo, k_hi, p.n_candidates)).astype(int))
            distortion = np.array([self._kmeans(sample, int(k), p.seed).inertia_ for k in ks])
            k = elbow_k(ks, distortion)
        if p.fit_sample is not None and n > p.fit_sample:
            # A subsample fixes the centres at a fraction of the cost; every descriptor is then
            # labelled by its nearest centre, which is what a full K-means step would do.
            fit_idx = np.sort(rng.choice(n, p.fit_sample, replace=False))
            centres = self._kmeans(descriptors[fit_idx], k, p.seed).cluster_centers_.astype(
                np.float32)
            labels = nearest_centre(descriptors, centres)
        else:
            km = self._kmeans(descriptors, k, p.seed)
            labels, centres = km.labels_.astype(np.int64), km.cluster_centers_.astype(np.float32)
        splits = 0
        if p.max_distance is not None:
            labels, centres, splits = self._enforce_cap(descriptors, labels, centres)
        radius = np.linalg.norm(descriptors - centres[labels], axis=1)
        self.info_ = {
            "elbow_k": k, "k": int(centres.shape[0]), "splits_for_cap": splits,
            "k_candidates": ks.tolist(), "distortion": [float(d) for d in distortion],
            "max_member_distance": float(radius.max()),
            "reason": ((f"K={k} given" if p.k is not None else
                        f"elbow of the distortion curve over K={ks.tolist()} gave K={k}")
                       + (f"; centres fitted on {p.fit_sample} of {n}"
                          if p.fit_sample is not None and n > p.fit_sample else "")
                       + (f"; {splits} splits enforced D={p.max_distance}" if splits else "")),
        }
        logger.info("kmeans_elbow: %s", self.info_["reason"])
        return labels, centres

    def _enforce_cap(self, x: np.ndarray, labels: np.ndarray,
                     centres: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
        p = self.params
        assert p.max_distance is not None
        centres_l = list(centres)
        splits = 0
        while True:
            dist = np.linalg.norm(x - np.asarray(centres_l)[labels], axis=1)
            worst = np.zeros(len(centres_l))
            np.maximum.at(worst, labels, dist)
            bad = np.flatnonzero(worst > p.max_distance)
            if bad.size == 0:
                break
            if len(centres_l) + bad.size > p.max_clusters:
                logger.warning("kmeans_elbow: cap D=%.4g not met for %d clusters: max_clusters=%d "
                               "reached", p.max_distance, bad.size, p.max_clusters)
                break
            for c in bad:
                members = np.flatnonzero(labels == c)
                if members.size < 2:
                    continue
                sub = self._kmeans(x[members], 2, p.seed + splits + 1)
                new_id = len(centres_l)
                centres_l[c] = sub.cluster_centers_[0].astype(np.float32)
                centres_l.append(sub.cluster_centers_[1].astype(np.float32))
                labels[members[sub.labels_ == 1]] = new_id
                splits += 1
        return labels, np.asarray(centres_l, dtype=np.float32), splits
