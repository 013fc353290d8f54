"""Online runs reproduce with the default (background) re-clustering: new clusters take
effect at a frame fixed in advance, and a saved map carries a pending clustering."""

from __future__ import annotations

from pathlib import Path

from seqlpd.online import LoopDetector
from tests.online_helpers import as_tuples, config, feed, stream


def _det() -> LoopDetector:
    det = LoopDetector.from_config(config(clusters=True))   # default online settings
    assert det.params.recluster == "background"
    return det


def test_two_default_runs_give_identical_closures() -> None:
    _, desc = stream(n_lap=220)
    runs = []
    for _ in range(2):
        det = _det()
        runs.append(as_tuples(feed(det, desc)))
        assert det.clusters is not None and det.clusters.n_reclusterings == 2
        det.close()
    assert runs[0] == runs[1] and len(runs[0]) > 50


def test_clusters_take_effect_at_the_fixed_frame() -> None:
    _, desc = stream(n_lap=60)
    det = _det()
    feed(det, desc, stop=149)
    assert det.clusters is not None and det.clusters.state is None
    assert det.clusters.pending == (100, 150)
    feed(det, desc, start=149, stop=150)
    assert det.clusters.state is not None and det.clusters.state.n_clustered == 100
    assert det.clusters.pending is None
    det.close()


def test_save_with_a_pending_clustering_then_continue(tmp_path: Path) -> None:
    _, desc = stream(n_lap=220)
    whole = _det()
    expected = as_tuples(feed(whole, desc))
    whole.close()
    for stop in (120, 620):   # each inside a pending background clustering
        det = _det()
        first = feed(det, desc, stop=stop)
        assert det.clusters is not None and det.clusters.pending is not None
        det.save(tmp_path / f"map{stop}.sqlite")
        det.close()
        resumed = LoopDetector.load(tmp_path / f"map{stop}.sqlite")
        assert resumed.clusters is not None and resumed.clusters.pending == det.clusters.pending
        rest = feed(resumed, desc, start=stop)
        resumed.close()
        assert as_tuples(first + rest) == expected, stop


def test_a_frame_that_fails_leaves_the_map_as_it_was() -> None:
    """All-or-nothing insert: an error inside the search or verification of a frame undoes
    its insertion, and the stream goes on as if the frame had never come."""
    import numpy as np
    import pytest

    from seqlpd.core.component import Params
    from seqlpd.core.verifier import Verification, Verifier

    class Flaky(Verifier[Params]):
        name = "flaky"
        fail = False

        def verify(self, query_points: np.ndarray, match_points: np.ndarray,
                   initial_yaw: float | None = None) -> Verification:
            if self.fail:
                raise RuntimeError("registration backend crashed")
            return Verification(True, np.eye(4), 1.0)

    _, desc = stream(n_lap=60)
    pts = np.random.default_rng(0).normal(size=(200, 3)).astype(np.float32)
    flaky = Flaky()
    det = LoopDetector.from_config(config(clusters=True), verifier=flaky,
                                   min_cluster_frames=50, recluster_every=50,
                                   recluster="sync")
    ref = LoopDetector.from_config(config(clusters=True), verifier=Flaky(),
                                   min_cluster_frames=50, recluster_every=50,
                                   recluster="sync")
    for i in range(150):
        det.add_descriptor(desc[i], timestamp=0.1 * i, points=pts)
        ref.add_descriptor(desc[i], timestamp=0.1 * i, points=pts)
    n, stats, closures = len(det), vars(det.stats).copy(), len(det.closures)
    labels = det.clusters.state.labels.copy()  # type: ignore[union-attr]
    flaky.fail = True
    with pytest.raises(RuntimeError, match="crashed"):
        det.add_descriptor(desc[150], timestamp=15.0, points=pts)
    assert len(det) == n and vars(det.stats) == stats and len(det.closures) == closures
    np.testing.assert_array_equal(det.clusters.state.labels, labels)  # type: ignore[union-attr]
    flaky.fail = False
    for i in range(150, len(desc)):
        det.add_descriptor(desc[i], timestamp=0.1 * i, points=pts)
        ref.add_descriptor(desc[i], timestamp=0.1 * i, points=pts)
    assert as_tuples(det.closures) == as_tuples(ref.closures)
