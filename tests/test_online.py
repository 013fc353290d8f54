"""The online detector on a synthetic descriptor stream: equivalence, exclusion, bad input."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from seqlpd.errors import ConfigError, InputError
from seqlpd.online import LoopDetector
from seqlpd.pipeline import Pipeline
from tests.online_helpers import as_tuples, config, detector, feed, stream


def test_online_matches_offline_pipeline_exhaustive() -> None:
    """Fed frame by frame, exhaustive SeqSLAM gives exactly the offline run's best matches."""
    _, d = stream()
    online = feed(detector(), d)
    pipe = Pipeline.from_config(config())
    pipe.build_index(d)
    offline = [(r.query, r.best.index, round(r.score, 5), r.best.reverse)
               for r in pipe.match_all(d) if r.best is not None]
    assert as_tuples(online) == offline
    assert len(online) > 200


def test_threshold_accepts_true_loops_both_directions() -> None:
    xy, d = stream()
    det = detector(threshold=-0.3)
    closures = feed(det, d)
    err = np.array([np.linalg.norm(xy[c.query] - xy[c.match]) for c in closures])
    assert len(closures) > 100
    assert (err < 8).mean() > 0.95  # revisits of the same place
    assert any(c.reverse for c in closures) and any(not c.reverse for c in closures)
    assert det.stats.candidates_rejected_score > 0
    assert det.closures == closures


def test_from_config_mapping_equals_components() -> None:
    _, d = stream(n_lap=80)
    a = feed(LoopDetector.from_config(config()), d)
    b = feed(detector(), d)
    assert as_tuples(a) == as_tuples(b)


def test_incremental_clusters_route_and_grow() -> None:
    xy, d = stream()
    det = detector(clusters=True, recluster="sync", min_cluster_frames=100, recluster_every=150,
                   threshold=-0.3)
    closures = feed(det, d)
    st = det.clusters.state  # type: ignore[union-attr]
    assert st is not None and len(st.labels) == len(d)
    assert det.clusters.n_reclusterings == 2  # type: ignore[union-attr]
    err = np.array([np.linalg.norm(xy[c.query] - xy[c.match]) for c in closures])
    assert len(closures) > 80 and (err < 8).mean() > 0.9
    # every member lies within the cap D of its centre, or opened its own cluster
    dist = np.linalg.norm(d - st.centres[st.labels], axis=1)
    assert (dist[st.n_clustered:] <= st.cap + 1e-5).all()


def test_new_cluster_opens_beyond_cap() -> None:
    _, d = stream()
    det = detector(clusters=True, recluster="manual", min_cluster_frames=100)
    feed(det, d, stop=100)
    det.recluster()
    k = len(det.clusters.state.centres)  # type: ignore[union-attr]
    far = -d[0]  # opposite direction on the unit sphere: beyond any cap
    det.add_descriptor(far, timestamp=100.0)
    st = det.clusters.state  # type: ignore[union-attr]
    assert len(st.centres) == k + 1 and st.key_index[-1] == 100 and st.labels[-1] == k


def test_exclusion_by_frames_and_seconds() -> None:
    _, d = stream()
    det = detector(exclude_recent=100)
    for c in feed(det, d):
        assert c.query - c.match >= 100
    det = detector(exclude_seconds=25.0)
    for c in feed(det, d):  # 10 Hz: 25 s is 250 frames
        assert c.query - c.match >= 250


def test_query_does_not_insert() -> None:
    _, d = stream()
    det = detector()
    feed(det, d, stop=300)
    n = len(det)
    got = det.query(descriptor=d[300])
    assert len(det) == n and det.stats.frames == 300 and len(det.closures) == len(
        [c for c in det.closures])
    added = det.add_descriptor(d[300], timestamp=30.0)
    assert as_tuples(got) == as_tuples(added)


def test_too_few_points_skipped_and_counted(caplog: pytest.LogCaptureFixture) -> None:
    det = detector(min_points=50)
    rng = np.random.default_rng(0)
    with caplog.at_level(logging.WARNING):
        assert det.add(rng.normal(size=(10, 3)).astype(np.float32)) == []
    assert det.stats.skipped_few_points == 1 and det.stats.frames == 1 and len(det) == 0
    assert "skipped" in caplog.text and "min_points=50" in caplog.text
    det.add(rng.normal(size=(500, 3)).astype(np.float32) * 10)
    assert len(det) == 1 and det.map.frame_of(0) == 1  # stream numbering counts the skip


def test_nonfinite_points_dropped_and_counted() -> None:
    det = detector()
    pts = np.random.default_rng(0).normal(size=(400, 3)).astype(np.float32) * 10
    pts[:7, 1] = np.nan
    det.add(pts)
    assert det.stats.dropped_nonfinite_points == 7 and len(det) == 1


def test_bad_input_errors() -> None:
    _, d = stream(n_lap=40)
    det = detector()
    det.add_descriptor(d[0], timestamp=1.0)
    with pytest.raises(InputError, match="goes backwards"):
        det.add_descriptor(d[1], timestamp=0.5)
    bad_pose = np.eye(4)
    bad_pose[0, 3] = np.nan
    with pytest.raises(InputError, match="NaN"):
        det.add_descriptor(d[1], timestamp=2.0, pose=bad_pose)
    with pytest.raises(InputError, match="dimension 64"):
        det.add_descriptor(np.zeros(32, np.float32), timestamp=2.0)
    with pytest.raises(InputError, match="shape"):
        det.add_descriptor(d[1], pose=np.eye(3))
    assert len(det) == 1  # nothing half-inserted
    with pytest.raises(InputError, match="needs a timestamp"):
        detector(exclude_seconds=1.0).add_descriptor(d[0])
    with pytest.raises(ConfigError, match=r"online\.recluster"):
        detector(recluster="sometimes")
    det.close()
    with pytest.raises(InputError, match="closed"):
        det.add_descriptor(d[2])
