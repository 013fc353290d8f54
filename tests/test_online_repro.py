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
