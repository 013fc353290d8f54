"""Coarse keys for the ``nearest`` search: Scan Context's ring keys, M2DP's sign-free
variants, the growing key index, and offline equal to online through them."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from seqlpd.descriptors.m2dp import M2DP
from seqlpd.descriptors.scancontext import ScanContext
from seqlpd.matching.nearest import KeyIndex, nearest_candidates
from seqlpd.online import LoopDetector
from seqlpd.pipeline import Pipeline
from tests.worlds import PointWorld


def turned(cloud: np.ndarray, degrees: float) -> np.ndarray:
    a = np.deg2rad(degrees)
    rot = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    return (np.asarray(cloud, np.float64)[:, :3] @ rot.T).astype(np.float32)


def scene(seed: int, n: int = 6000) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.c_[rng.uniform(-40, 40, (n, 2)), rng.gamma(2.0, 1.5, n)].astype(np.float32)


def test_key_index_follows_a_growing_and_shrinking_map() -> None:
    rng = np.random.default_rng(0)
    db = rng.normal(size=(300, 1200)).astype(np.float32)
    sc = ScanContext()
    index = KeyIndex(sc.key, top_k=7, spread=1)
    for n in (10, 11, 250, 120, 300):  # 120: a rolled-back insert left a shorter map
        got = index.candidates(db[:n], db[n - 1], limit=max(n - 5, 0))
        keys = sc.key(db[:n])
        want = nearest_candidates(keys, sc.key(db[n - 1:n])[0], max(n - 5, 0), 7, 1)
        np.testing.assert_array_equal(got, want)
    # a rolled-back insert: row 300 is searched with (not as) a candidate, then replaced
    grown = np.vstack([db, db[:1]])
    index.candidates(grown, grown[-1], limit=300)
    grown[-1] = db[5]
    got = index.candidates(grown, db[5], limit=301)
    np.testing.assert_array_equal(
        got, nearest_candidates(sc.key(grown), sc.key(db[5:6])[0], 301, 7, 1))
    assert 300 in got
    plain = KeyIndex(None, top_k=3, spread=0)
    np.testing.assert_array_equal(plain.candidates(db[:50], db[7], 50),
                                  nearest_candidates(db[:50], db[7], 50, 3, 0))


def test_ring_keys_find_a_place_driven_the_other_way() -> None:
    sc = ScanContext()
    places = [scene(s) for s in range(40)]
    db = sc.describe(places)
    query = sc.describe([turned(places[17], 180.0)])[0]
    by_key = nearest_candidates(sc.key(db), sc.key(query[None])[0], len(db), 1)
    by_l2 = nearest_candidates(db, query, len(db), 1)
    assert by_key.tolist() == [17]
    assert sc.distance(db, query[None])[:, 0].argmin() == 17
    assert by_l2.tolist() != [17]  # why the key is needed: plain L2 is not yaw-invariant


def test_m2dp_match_rule_is_free_of_the_sign_trade_off() -> None:
    cloud = scene(3)
    back = turned(cloud, 180.0) + np.float32([0.5, -0.3, 0.0])
    m = M2DP(sign_rule="match")
    a, b, c = m.describe([cloud, back, scene(4)])
    assert m.dim == 2 * 192 and m.has_own_distance and m.has_key
    assert m.distance(a[None], b[None])[0, 0] < 1e-4
    assert m.distance(a[None], c[None])[0, 0] > 0.02
    d = m.distance(np.stack([a, c]), np.stack([b, c, a]))
    np.testing.assert_allclose(d, m.distance(np.stack([b, c, a]), np.stack([a, c])).T,
                               atol=1e-12)
    np.testing.assert_allclose(m.key(a[None]), m.key(b[None]), atol=1e-5)
    matlab = M2DP(sign_rule="matlab")
    ma, mb = matlab.describe([cloud, back])
    assert np.linalg.norm(ma - mb) > 10 * m.distance(a[None], b[None])[0, 0] + 1e-3
    np.testing.assert_allclose(np.sort(a.reshape(2, -1), axis=0)[:, :8],
                               np.sort(b.reshape(2, -1), axis=0)[:, :8], atol=1e-5)  # swapped


def test_m2dp_matlab_match_keeps_matlab_for_same_direction_and_turns_for_reverse() -> None:
    cloud = scene(3)
    again = cloud + np.float32([0.5, -0.3, 0.0])
    back = turned(cloud, 180.0) + np.float32([0.5, -0.3, 0.0])
    matlab = M2DP(sign_rule="matlab")
    m = M2DP(sign_rule="matlab_match")
    a, s, b, c = m.describe([cloud, again, back, scene(4)])
    # The first variant is MATLAB's descriptor, so same-direction distances are MATLAB's.
    ma, ms = matlab.describe([cloud, again])
    np.testing.assert_allclose(a[:192], ma, atol=1e-6)
    assert m.distance(a[None], s[None])[0, 0] == pytest.approx(
        matlab.distance(ma[None], ms[None])[0, 0], abs=1e-6)
    # A reverse revisit matches through the turned variant; MATLAB's rule alone misses it.
    assert m.distance(a[None], b[None])[0, 0] < 1e-4
    mb = matlab.describe([back])[0]
    assert np.linalg.norm(ma - mb) > 0.05
    assert m.distance(a[None], c[None])[0, 0] > 0.05
    np.testing.assert_allclose(m.key(a[None]), m.key(b[None]), atol=1e-5)
    d = m.distance(np.stack([a, c]), np.stack([b, c, a]))
    np.testing.assert_allclose(d, m.distance(np.stack([b, c, a]), np.stack([a, c])).T,
                               atol=1e-12)


CFG: dict[str, Any] = {
    "name": "keys",
    "descriptor": {"type": "scancontext", "params": {"max_range": 25.0}},
    "matcher": {"type": "seqslam", "params": {"ds": 4, "contrast_window": 0, "min_length": 2,
                                              "exclude_recent": 20, "spacing": 3.0,
                                              "max_frames": 30}},
    "search": {"mode": "nearest", "top_k": 10, "spread": 2},
    "evaluation": {"radius": 4.0, "min_gap_frames": 20},
    "runtime": {"progress": False, "plots": False},
}


@pytest.mark.parametrize("descriptor", [CFG["descriptor"],
                                        {"type": "m2dp", "params": {"sign_rule": "match"}}],
                         ids=["scancontext", "m2dp_match"])
def test_offline_equals_online_through_the_keys(descriptor: dict[str, Any]) -> None:
    world = PointWorld(n_lap=25, radius=12.0 if descriptor["type"] == "scancontext" else 8.0)
    cfg = {**CFG, "descriptor": descriptor}
    res = Pipeline.from_config(cfg).run(world)
    offline = [(r.query, r.best.index, r.score) for r in res.results if r.best is not None]
    det = LoopDetector.from_config(cfg)
    online = []
    for i in range(len(world)):
        f = world[i]
        online += [(c.query, c.match, c.score)
                   for c in det.add(f.points, timestamp=f.timestamp, pose=f.pose)]
    assert len(offline) > 20
    assert [o[:2] for o in offline] == [o[:2] for o in online]
    np.testing.assert_allclose([o[2] for o in offline], [o[2] for o in online], rtol=1e-6)
    assert res.metrics["max_f1"] > 0.5
