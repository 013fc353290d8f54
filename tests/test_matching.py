"""Single-frame and SeqSLAM matchers, and the coarse-to-fine index, on synthetic loops."""

from __future__ import annotations

import numpy as np
import pytest

from seqlpd.errors import ConfigError, InputError
from seqlpd.matching.coarse_to_fine import CoarseToFineIndex
from seqlpd.plugins.registry import build
from tests.synthetic import place_descriptors, route_with_loops

N_LAP = 200


@pytest.fixture(scope="module")
def stream() -> np.ndarray:
    return place_descriptors(route_with_loops(N_LAP), noise=0.2)


def test_single_frame_finds_the_same_place_a_lap_earlier(stream: np.ndarray) -> None:
    m = build("matcher", "single_frame", exclude_recent=50)
    m.fit(stream)
    q = N_LAP + 37
    res = m.match(stream[q], query_index=q, k=5)
    assert abs(res.best.index - 37) <= 2
    assert [c.distance for c in res.candidates] == sorted(c.distance for c in res.candidates)


def test_single_frame_excludes_recent_frames(stream: np.ndarray) -> None:
    m = build("matcher", "single_frame", exclude_recent=50)
    m.fit(stream)
    res = m.match(stream[120], query_index=120, k=20)
    assert all(c.index <= 70 for c in res.candidates)
    assert m.match(stream[30], query_index=30).candidates == ()


def test_seqslam_matches_forward_and_reverse(stream: np.ndarray) -> None:
    m = build("matcher", "seqslam", ds=10)
    m.fit(stream)
    q = N_LAP + 80
    fwd = m.match(stream[q - 9:q + 1], query_index=q)
    assert abs(fwd.best.index - 80) <= 2 and not fwd.best.reverse
    # third lap is driven backwards: frame 2*N_LAP + i sits where frame N_LAP - 1 - i sat
    q = 2 * N_LAP + 60
    rev = m.match(stream[q - 9:q + 1], query_index=q)
    assert abs(rev.best.index - (N_LAP - 1 - 60)) <= 3 or abs(
        rev.best.index - (2 * N_LAP - 1 - 60)) <= 3
    assert rev.best.reverse


def test_seqslam_without_reverse_cannot_follow_a_reverse_drive(stream: np.ndarray) -> None:
    q = 2 * N_LAP + 60
    with_rev = build("matcher", "seqslam", ds=10)
    no_rev = build("matcher", "seqslam", ds=10, reverse=False)
    for m in (with_rev, no_rev):
        m.fit(stream)
    a = with_rev.match(stream[q - 9:q + 1], query_index=q)
    b = no_rev.match(stream[q - 9:q + 1], query_index=q)
    assert a.score > b.score


def test_seqslam_respects_candidates(stream: np.ndarray) -> None:
    m = build("matcher", "seqslam")
    m.fit(stream)
    q = N_LAP + 80
    cand = np.arange(100, 150)
    res = m.match(stream[q - 9:q + 1], query_index=q, candidates=cand, k=3)
    assert all(100 <= c.index < 150 for c in res.candidates)


@pytest.mark.parametrize("params, key", [({"ds": -1}, "params.ds"),
                                         ({"vmin": 1.5, "vmax": 1.0}, "params"),
                                         ({"dss": 4}, "params.dss")])
def test_seqslam_rejects_bad_params(params: dict, key: str) -> None:
    with pytest.raises(ConfigError) as e:
        build("matcher", "seqslam", **params)
    assert key in str(e.value)
    if "dss" in params:
        assert "did you mean 'ds'" in str(e.value)


def test_matchers_reject_non_finite_and_wrong_dim(stream: np.ndarray) -> None:
    m = build("matcher", "single_frame")
    m.fit(stream)
    bad = stream[5].copy()
    bad[3] = np.nan
    with pytest.raises(InputError, match="NaN"):
        m.match(bad, query_index=300)
    with pytest.raises(InputError, match="dimension"):
        m.match(np.ones(7, np.float32), query_index=300)
    with pytest.raises(InputError, match="non-empty"):
        m.fit(np.zeros((3, 0), np.float32))


def test_empty_database_gives_no_candidates() -> None:
    for name in ("single_frame", "seqslam"):
        m = build("matcher", name)
        m.fit(np.zeros((0, 8), np.float32))
        assert m.match(np.ones(8, np.float32), query_index=0).candidates == ()


def test_coarse_to_fine_routes_to_the_right_cluster(stream: np.ndarray) -> None:
    clusters = build("clusterer", "kmeans_elbow", k_min=4, k_max=30).fit(stream[:N_LAP])
    index = CoarseToFineIndex(stream[:N_LAP], clusters, top_clusters=2)
    hits = 0
    for q in range(N_LAP, 2 * N_LAP, 5):
        cand = index.candidates(stream[q])
        hits += int(np.min(np.abs(cand - (q - N_LAP))) <= 2)
        assert np.all(np.diff(cand) > 0)
    assert hits / len(range(N_LAP, 2 * N_LAP, 5)) > 0.9


def test_extend_indexes_new_rows_as_a_refit_would(stream: np.ndarray) -> None:
    for name in ("seqslam", "single_frame"):
        grown, whole = build("matcher", name), build("matcher", name)
        grown.fit(stream[:200])
        for n in (201, 350, 500):
            grown.extend(stream[:n])
        whole.fit(stream[:500])
        for i in (300, 450, 499):
            q = stream[max(0, i - whole.window + 1):i + 1]
            a, b = grown.match(q, query_index=i, k=3), whole.match(q, query_index=i, k=3)
            assert [c.index for c in a.candidates] == [c.index for c in b.candidates]
            assert a.score == pytest.approx(b.score)
        bad = stream[:510].copy()
        bad[505, 0] = np.nan
        with pytest.raises(InputError, match="row 505"):
            grown.extend(bad)
