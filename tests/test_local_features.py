"""LPD-Net local features: values against a per-point loop, options and bad input."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from seqlpd.descriptors.local_features import (
    LPD_LIGHT_FEATURES,
    LPD_NET_FEATURES,
    local_features,
    normalise_features,
)
from seqlpd.errors import InputError


@pytest.fixture
def cloud() -> np.ndarray:
    rng = np.random.default_rng(1)
    return rng.normal(size=(600, 3)) * [5.0, 3.0, 1.0]


def _loop_features(pts: np.ndarray, k: int) -> np.ndarray:
    """The definitions, one point at a time (the slow reference)."""
    _, idx = cKDTree(pts).query(pts, k=k)
    out = []
    for nb in idx:
        p = pts[nb]
        cov = np.cov(p.T)                       # centred, divided by k - 1
        w, v = np.linalg.eigh(cov)
        l1, l2, l3 = w[::-1]
        mu = np.linalg.eigvalsh(cov[:2, :2])[::-1]
        z = p[:, 2] - p[:, 2].min()
        e = w[::-1] / w.sum()
        r = np.linalg.norm(p - p[0], axis=1).max()
        out.append([l3 / w.sum(), np.cbrt(l1 * l2 * l3) / w.sum(), (l1 - l2) / l1,
                    -(e * np.log(e)).sum(), k / (4 / 3 * np.pi * r ** 3),
                    1 - abs(v[2, 0]), z.max(), z.var(), mu.sum(), mu[1] / mu[0]])
    return np.array(out)


def test_fixed_k_matches_loop(cloud: np.ndarray) -> None:
    fast = local_features(cloud, features=LPD_NET_FEATURES, normalise=False)
    slow = _loop_features(cloud, 20)
    np.testing.assert_allclose(fast, slow, rtol=1e-4, atol=1e-8)


def test_light_features_are_the_last_four(cloud: np.ndarray) -> None:
    light = local_features(cloud, normalise=False)
    full = local_features(cloud, features=LPD_NET_FEATURES, normalise=False)
    assert LPD_NET_FEATURES[6:] == LPD_LIGHT_FEATURES
    np.testing.assert_allclose(light, full[:, 6:], rtol=1e-6)


def test_verticality_uses_eigenvector_columns() -> None:
    # A horizontal plane: the normal is z, so verticality is 0 (rows would give other values).
    rng = np.random.default_rng(0)
    pts = np.c_[rng.uniform(-5, 5, (400, 2)), rng.normal(0, 1e-3, 400)]
    v = local_features(pts, features=("verticality",), normalise=False)[:, 0]
    assert np.all(v < 0.01)
    wall = pts[:, [0, 2, 1]]                    # a vertical plane: normal horizontal
    v = local_features(wall, features=("verticality",), normalise=False)[:, 0]
    assert np.all(v > 0.99)


def test_adaptive_matches_brute_force_choice(cloud: np.ndarray) -> None:
    ks = np.arange(20, 101, 10)
    got = local_features(cloud, adaptive=True, features=LPD_NET_FEATURES, normalise=False)
    _, idx = cKDTree(cloud).query(cloud, k=100)
    for i in range(0, len(cloud), 97):
        ents = []
        for k in ks:
            lam = np.clip(np.linalg.eigvalsh(np.cov(cloud[idx[i, :k]].T)), 0, None)
            e = lam / lam.sum()
            ents.append(-(e * np.log(e)).sum())
        k = ks[int(np.argmin(ents))]
        p = cloud[idx[i, :k]]
        z = p[:, 2] - p[:, 2].min()
        mu = np.linalg.eigvalsh(np.cov(p.T)[:2, :2])[::-1]
        np.testing.assert_allclose(got[i, 6:], [z.max(), z.var(), mu.sum(), mu[1] / mu[0]],
                                   rtol=1e-5)
        np.testing.assert_allclose(got[i, 3], min(ents), rtol=1e-5)


def test_normalisation_range_and_non_finite() -> None:
    f = np.array([[0.0, np.nan, 1.0], [2.0, 5.0, 1.0], [4.0, np.inf, 1.0]])
    n = normalise_features(f)
    np.testing.assert_allclose(n[:, 0], [0, 0.5, 1])
    assert n[0, 1] == 0.0 and n[2, 1] == 1.0     # NaN -> 0, inf -> 1
    np.testing.assert_allclose(n[:, 2], 0.0)      # a constant column carries nothing
    out = local_features(np.random.default_rng(0).normal(size=(300, 3)))
    assert out.dtype == np.float32 and out.min() >= 0 and out.max() <= 1


def test_bad_input() -> None:
    with pytest.raises(InputError, match="at least 21"):
        local_features(np.zeros((20, 3)))
    with pytest.raises(InputError, match="at least 101"):
        local_features(np.random.default_rng(0).normal(size=(50, 3)), adaptive=True)
    pts = np.random.default_rng(0).normal(size=(100, 3))
    pts[5, 1] = np.nan
    with pytest.raises(InputError, match="1 points with NaN"):
        local_features(pts)
    with pytest.raises(InputError, match="valid: curvature_change"):
        local_features(np.zeros((100, 3)), features=("height",))
