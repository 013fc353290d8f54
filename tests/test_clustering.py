"""K-means++ with the elbow method and the distance cap, and canopy clustering."""

from __future__ import annotations

import numpy as np
import pytest

from seqlpd.clustering.kmeans_elbow import elbow_k
from seqlpd.errors import ConfigError, InputError
from seqlpd.plugins.registry import build


def blobs(k: int = 6, n: int = 60, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    centres = rng.normal(scale=10, size=(k, 16))
    labels = np.repeat(np.arange(k), n)
    return (centres[labels] + rng.normal(size=(k * n, 16))).astype(np.float32), labels


def test_elbow_of_a_known_curve() -> None:
    ks = np.array([1, 2, 3, 4, 5, 6, 7, 8])
    d = np.array([100, 50, 12, 10, 9, 8, 7.5, 7])
    assert elbow_k(ks, d) == 3


def test_elbow_recovers_the_number_of_blobs() -> None:
    x, _ = blobs(6)
    res = build("clusterer", "kmeans_elbow", k_min=2, k_max=20, n_candidates=19).fit(x)
    assert res.info["elbow_k"] == 6
    assert res.n_clusters == 6


def test_distance_cap_holds_and_is_reported() -> None:
    x, _ = blobs(6)
    cap = 3.0
    res = build("clusterer", "kmeans_elbow", k_max=4, n_candidates=3, max_distance=cap).fit(x)
    dist = np.linalg.norm(x - res.centres[res.labels], axis=1)
    assert dist.max() <= cap + 1e-5
    assert res.info["splits_for_cap"] > 0
    assert "D=3.0" in str(res.info["reason"])


@pytest.mark.parametrize("name", ["kmeans_elbow", "canopy"])
def test_super_keyframes_are_nearest_members(name: str) -> None:
    x, _ = blobs(5)
    res = build("clusterer", name).fit(x)
    assert res.labels.shape == (len(x),)
    assert set(np.unique(res.labels)) == set(range(res.n_clusters))
    for k, sk in enumerate(res.super_keyframes):
        members = res.members(k)
        assert sk in members
        d = np.linalg.norm(x[members] - res.centres[k], axis=1)
        assert np.isclose(np.linalg.norm(x[sk] - res.centres[k]), d.min())


def test_canopy_thresholds_must_be_ordered() -> None:
    with pytest.raises(ConfigError, match="t1 > t2"):
        build("clusterer", "canopy", t1=0.2, t2=0.5)


def test_canopy_finds_separated_blobs() -> None:
    x, truth = blobs(4)
    res = build("clusterer", "canopy", t1=0.5, t2=0.3).fit(x)
    # every canopy is pure: blobs are far apart compared with the thresholds
    for k in range(res.n_clusters):
        assert np.unique(truth[res.members(k)]).size == 1


@pytest.mark.parametrize("bad", [np.zeros((0, 4)), np.array([[1.0, np.inf]]), np.ones(5)])
def test_clusterers_reject_bad_batches(bad: np.ndarray) -> None:
    with pytest.raises(InputError):
        build("clusterer", "kmeans_elbow").fit(bad)
