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
