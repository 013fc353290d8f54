"""The assembly layer: one owner of building components and of the shared rules, the
closures it gives are those of the code before it, and the bugs it removed stay removed."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from seqlpd.assembly import assemble, build_block, search_policy
from seqlpd.config.loader import load_config
from seqlpd.core.recent import RecentPolicy, travelled_distance
from seqlpd.errors import ConfigError, InputError
from seqlpd.online import LoopDetector
from seqlpd.pipeline import Pipeline
from tests.online_helpers import DIM, config, detector, feed, stream
from tests.worlds import PointWorld

DATA = Path(__file__).parent / "data"

#: The configs of tests/data/regression_closures.json (see tests/data/README.md).
REGRESSION: dict[str, Any] = {
    "name": "regression",
    "descriptor": {"type": "m2dp", "params": {"sign_rule": "skew"}},
    "clusterer": {"type": "kmeans_elbow", "params": {"k_max": 12}},
    "matcher": {"type": "seqslam", "params": {"ds": 5, "exclude_recent": 30, "min_length": 3,
                                              "contrast_window": 0}},
    "search": {"mode": "coarse_to_fine", "top_clusters": 2},
    "evaluation": {"radius": 4.0, "min_gap_frames": 30},
    "runtime": {"progress": False, "plots": False},
    "online": {"recluster": "sync", "min_cluster_frames": 60, "recluster_every": 80},
}
REGRESSION_SINGLE = {**REGRESSION, "name": "regression_single",
                     "matcher": {"type": "single_frame", "params": {"exclude_recent": 30}},
                     "search": {"mode": "exhaustive"}}


def _rows(closures: list[Any]) -> list[list[Any]]:
    return [[c[0], c[1], round(float(c[2]), 5)] for c in closures]


def _same_rows(got: list[list[Any]], gold: list[list[Any]], xy: np.ndarray) -> bool:
    """Same queries, matches at the same place (within 1 m: the route's laps repeat places
    exactly, and another CPU's BLAS can flip such a tie) and scores within 6e-4 (M2DP's SVD
    differs in the last bits between CPUs, which moves these near-zero SeqSLAM scores)."""
    def same_match(a: int, b: int) -> bool:
        return a == b or (a >= 0 and b >= 0 and float(np.linalg.norm(xy[a] - xy[b])) < 1.0)

    return len(got) == len(gold) and all(
        g[0] == w[0] and same_match(g[1], w[1]) and (g[2] == w[2] or abs(g[2] - w[2]) <= 6e-4)
        for g, w in zip(got, gold, strict=True))


def test_closures_are_unchanged_by_the_assembly_layer() -> None:
    gold = json.loads((DATA / "regression_closures.json").read_text())
    world = PointWorld(n_lap=60)
    assert len(world) == gold["n_frames"]
    xy = np.asarray(world.poses)[:, :2, 3]
    for key, cfg in (("seqslam", REGRESSION), ("single", REGRESSION_SINGLE)):
        res = Pipeline.from_config(cfg).run(world)
        offline = [(r.query, r.best.index if r.best else -1, r.score) for r in res.results]
        assert _same_rows(_rows(offline), gold[f"offline_{key}"], xy), key
        det = LoopDetector.from_config(cfg)
        online: list[Any] = []
        for i in range(len(world)):
            f = world[i]
            online += det.add(f.points, timestamp=f.timestamp, pose=f.pose)
        det.close()
        got = _rows([(c.query, c.match, c.score) for c in online])
        assert _same_rows(got, gold[f"online_{key}"], xy), key


def _same_place_stream(n: int = 30) -> np.ndarray:
    rng = np.random.default_rng(0)
    base = rng.normal(size=DIM).astype(np.float32)
    return base + rng.normal(scale=1e-3, size=(n, DIM)).astype(np.float32)


def test_online_exclude_recent_replaces_the_matchers_own() -> None:
    """Was: the detector's exclude_recent=5 applied, then the matcher's 50 as well: 0
    closures over 30 near-identical frames instead of 25."""
    desc = _same_place_stream()
    cfg = {**config(), "matcher": {"type": "single_frame", "params": {"exclude_recent": 50}}}
    det = LoopDetector.from_config(cfg, exclude_recent=5)
    closures = feed(det, desc)
    assert len(closures) == 25
    assert all(c.query - c.match >= 5 for c in closures)
    # and the matcher's own value holds when the online one is not set
    assert feed(LoopDetector.from_config(cfg), desc) == []


def test_offline_and_online_share_the_recent_frame_policy() -> None:
    cfg = {**REGRESSION_SINGLE, "online": {"exclude_recent": 70}}
    a = assemble(cfg)
    assert a.recent == RecentPolicy(frames=70)
    res = Pipeline(a).run(PointWorld(n_lap=60))
    matched = [(r.query, r.best.index) for r in res.results if r.best]
    assert matched and all(q - m >= 70 for q, m in matched)
    assert min(q for q, _ in matched) == 70  # frame 70 may match frame 0, no earlier one


def test_recent_policy_in_frames_seconds_and_metres() -> None:
    t = np.arange(10.0)
    travelled = travelled_distance(np.c_[np.arange(10.0) * 2.0, np.zeros(10), np.zeros(10)])
    assert RecentPolicy(frames=3).limit(9, 10) == 7
    assert RecentPolicy(frames=0).limit(9, 10) == 10
    assert RecentPolicy(frames=3).limit(None, 10) == 10
    assert RecentPolicy(frames=1, seconds=4.0).limit(9, 10, timestamps=t, query_time=9.0) == 6
    assert RecentPolicy(frames=1, metres=5.0).limit(
        9, 10, travelled=travelled, query_travelled=float(travelled[9])) == 7
    with pytest.raises(InputError, match=r"exclude_seconds.*timestamp"):
        RecentPolicy(seconds=1.0).limit(3, 10)
    with pytest.raises(InputError, match=r"exclude_metres.*pose"):
        RecentPolicy(metres=1.0).limit(3, 10)
    with pytest.raises(InputError, match="exclude_recent"):
        RecentPolicy(frames=-1)


def test_online_exclude_metres_uses_the_poses() -> None:
    xy, desc = stream(n_lap=60)
    det = LoopDetector.from_config({**config(), "matcher": {
        "type": "single_frame", "params": {"exclude_recent": 0}}}, exclude_metres=30.0,
        exclude_recent=1)
    pose = np.eye(4)
    travelled = travelled_distance(np.c_[xy, np.zeros(len(xy))])
    for i, d in enumerate(desc):
        pose = pose.copy()
        pose[:2, 3] = xy[i]
        for c in det.add_descriptor(d, pose=pose):
            assert travelled[c.query] - travelled[c.match] >= 30.0
    with pytest.raises(InputError, match="exclude_metres is set"):
        det.add_descriptor(desc[0])


def test_the_assembly_decides_search_and_verifier_once() -> None:
    cfg, _ = load_config({**REGRESSION, "search": {"mode": "exhaustive"}})
    assert not search_policy(cfg).coarse_to_fine
    a = assemble(cfg, verifier="none")
    assert a.clusterer is None and a.verifier is None
    assert a.online.top_clusters == cfg.search.top_clusters
    b = assemble(REGRESSION, top_clusters=5)
    assert b.clusterer is not None and b.online.top_clusters == 5 and b.search.top_clusters == 2
    assert b.blocks()["matcher"] == {"type": "seqslam",
                                     "params": b.matcher.params.model_dump(mode="json")}
    with pytest.raises(ConfigError, match=r"online\.threshol"):
        assemble(REGRESSION, threshol=1.0)


def test_build_block_names_the_bad_key() -> None:
    with pytest.raises(ConfigError, match="did you mean 'ds'"):
        build_block("matcher", {"type": "seqslam", "params": {"dss": 3}})


def test_snapshot_restore_continues_the_stream_exactly() -> None:
    _, desc = stream(n_lap=80)
    settings = {"min_cluster_frames": 60, "recluster_every": 50, "recluster": "sync"}
    full = LoopDetector.from_assembly(detector(clusters=True, **settings).assembly)
    expected = feed(full, desc)
    half = detector(clusters=True, **settings)
    first = feed(half, desc, stop=150)
    snap = half.snapshot()
    assert len(snap.entries) == 150 and snap.blocks["clusterer"] is not None
    resumed = LoopDetector.restore(snap)
    rest = feed(resumed, desc, start=150)
    assert [(c.query, c.match) for c in first + rest] == [(c.query, c.match) for c in expected]


def test_recluster_without_waiting_runs_in_the_background() -> None:
    """Was: recluster(wait=False) did nothing."""
    _, desc = stream(n_lap=60)
    det = detector(clusters=True, recluster="manual")
    feed(det, desc, stop=120)
    assert det.clusters is not None and det.clusters.state is None
    det.recluster(wait=False)
    det.wait_for_clustering()
    assert det.clusters.n_reclusterings == 1
    assert det.clusters.state is not None and len(det.clusters.state.labels) == 120
    det.close()
