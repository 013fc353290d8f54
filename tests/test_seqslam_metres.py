"""SeqSLAM with the sequence in metres: equal to frames on an evenly spaced drive, unchanged
by a vehicle that stops (frames repeated), and an error without travelled distances."""

from __future__ import annotations

import numpy as np
import pytest

from seqlpd.core.recent import RecentPolicy, travelled_distance
from seqlpd.errors import InputError
from seqlpd.plugins.registry import build
from tests.synthetic import place_descriptors, route_with_loops

MATCHER = {"ds": 6, "vmin": 1.0, "vmax": 1.0, "contrast_window": 0, "exclude_recent": 30,
           "reverse": True}


def _drive(spacing: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    xy = route_with_loops(n_lap=80, spacing=spacing)
    desc = place_descriptors(xy, dim=32, noise=0.05, scale=6.0)
    return desc.astype(np.float32), travelled_distance(np.c_[xy, np.zeros(len(xy))])


def _matches(m: object, desc: np.ndarray, t: np.ndarray | None, queries: list[int]
             ) -> list[int]:
    out = []
    m.fit(desc, travelled=t)  # type: ignore[attr-defined]
    w = m.window  # type: ignore[attr-defined]
    tt = travelled_distance(np.c_[np.arange(len(desc)) * 2.0, np.zeros((len(desc), 2))]) \
        if t is None else t
    recent = RecentPolicy(metres=60.0)  # the same stretch of road excluded on both drives
    for i in queries:
        lo = max(0, i - w + 1)
        limit = recent.limit(i, len(desc), travelled=tt, query_travelled=float(tt[i]))
        res = m.match(desc[lo:i + 1], query_index=i, limit=limit,  # type: ignore[attr-defined]
                      query_travelled=None if t is None else t[lo:i + 1])
        out.append(res.best.index if res.best else -1)
    return out


def test_metres_equal_frames_on_an_evenly_spaced_drive() -> None:
    desc, t = _drive(2.0)
    queries = list(range(100, len(desc), 7))
    frames = _matches(build("matcher", "seqslam", **MATCHER), desc, None, queries)
    metres = _matches(build("matcher", "seqslam", **MATCHER, spacing=2.0), desc, t, queries)
    assert frames == metres and sum(m >= 0 for m in metres) > 10


def test_a_stopped_vehicle_does_not_change_the_metre_sequence() -> None:
    desc, t = _drive(2.0)
    rng = np.random.default_rng(0)
    repeat = rng.integers(1, 4, len(desc))      # each place held for 1-3 frames
    order = np.repeat(np.arange(len(desc)), repeat)
    slow_desc, slow_t = desc[order], t[order]
    queries = list(range(100, len(desc), 7))
    slow_q = [int(np.flatnonzero(order == q)[-1]) for q in queries]
    params = {**MATCHER, "spacing": 2.0}
    base = _matches(build("matcher", "seqslam", **params), desc, t, queries)
    slow = _matches(build("matcher", "seqslam", **params), slow_desc, slow_t, slow_q)
    assert [order[m] if m >= 0 else -1 for m in slow] == base


def test_metres_need_travelled_distances() -> None:
    desc, _ = _drive()
    m = build("matcher", "seqslam", **MATCHER, spacing=2.0)
    with pytest.raises(InputError, match="metres travelled"):
        m.fit(desc)


@pytest.mark.parametrize("contrast", [0, 4])
@pytest.mark.parametrize("spread_out", [False, True])
def test_differences_equal_the_distance_at_every_trajectory_point(contrast: int,
                                                                  spread_out: bool) -> None:
    """Candidates close together (one comparison of every visited row with every step) and
    spread over the map (each step against its own rows) give the distance itself."""
    rng = np.random.default_rng(3)
    n = 3000
    db = rng.normal(size=(n, 16)).astype(np.float32)
    m = build("matcher", "seqslam", ds=5, spacing=4.0, max_frames=30, contrast_window=contrast)
    m.fit(db, travelled=np.arange(n, dtype=float))
    m.query_travelled = np.arange(n - 30, n, dtype=float)
    top = rng.choice(n - 100, 40, replace=False) if spread_out else 1000 + np.arange(40)
    cand = np.unique(top)
    q, idx, valid = m._metre_trajectories(db[n - 30:], cand, m.velocities(), n - 50)
    enhanced, raw = m._differences(q, np.where(valid, idx, 0), valid, n - 50)
    c, v, t = np.nonzero(valid)
    want = np.linalg.norm(db[idx[c, v, t]] - q[t], axis=1)
    np.testing.assert_allclose(raw[c, v, t], want, rtol=1e-4, atol=1e-4)
    assert (raw[~valid] == 0).all()
    if contrast == 0:
        np.testing.assert_array_equal(enhanced, raw)


def test_remembered_pair_distances_match_fresh_ones_and_are_computed_once() -> None:
    from seqlpd.matching import seqslam

    desc, _ = _drive(2.0)
    pairs: list[int] = []

    def l2(a: np.ndarray, b: np.ndarray) -> np.ndarray:  # a pairwise distance, row by row
        pairs.append(len(a) * len(b))
        return np.stack([np.linalg.norm(b - row, axis=1) for row in a])

    def run(fresh: bool) -> list[tuple[object, ...]]:
        m = build("matcher", "seqslam", **MATCHER)
        m.distance_fn = l2
        m.fit(desc)
        out = []
        for i in range(100, 220):
            if fresh:
                m._memo.clear()
            res = m.match(desc[i - m.window + 1:i + 1], query_index=i, k=3)
            out.append((res.score, *[(c.index, c.distance) for c in res.candidates]))
        return out

    fresh = run(True)
    computed_fresh = sum(pairs)
    pairs.clear()
    assert run(False) == fresh
    assert sum(pairs) < 0.5 * computed_fresh
    m = build("matcher", "seqslam", **MATCHER)
    m.distance_fn = l2
    m.fit(desc)
    for i in range(100, 100 + seqslam.MEMO_STEPS + 20):
        m.match(desc[i - m.window + 1:i + 1], query_index=i)
    assert len(m._memo) == seqslam.MEMO_STEPS
    m.fit(desc[:50])  # a refit forgets them
    assert len(m._memo) == 0
