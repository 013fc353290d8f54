"""End to end: a pipeline over a small world writes a complete, scored run folder."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from seqlpd.errors import InputError
from seqlpd.pipeline import Pipeline
from tests.worlds import PointWorld

CFG = {
    "name": "e2e",
    "descriptor": {"type": "m2dp"},
    "clusterer": {"type": "kmeans_elbow", "params": {"k_max": 12}},
    "matcher": {"type": "seqslam", "params": {"ds": 5, "exclude_recent": 30}},
    "search": {"mode": "coarse_to_fine", "top_clusters": 3},
    "evaluation": {"radius": 4.0, "min_gap_frames": 30},
    "runtime": {"progress": False},
}


@pytest.fixture(scope="module")
def world() -> PointWorld:
    return PointWorld(n_lap=80)


@pytest.fixture(scope="module")
def run(world: PointWorld, tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    out = tmp_path_factory.mktemp("runs")
    return Pipeline.from_config(CFG).run(world, out=out), out


def test_run_folder_is_complete(run) -> None:  # type: ignore[no-untyped-def]
    res, out = run
    folder = res.folder
    assert folder.parent == out / "e2e" and (out / "e2e" / "latest").resolve() == folder
    for name in ("metrics.json", "closures.csv", "pr_curve.csv", "config.yaml", "pr_curve.png",
                 "difference_matrix.png", "trajectory.png"):
        assert (folder / name).is_file(), name
    m = json.loads((folder / "metrics.json").read_text())
    for key in ("max_f1", "recall_at_100_precision", "average_precision", "n_queries",
                "n_true_loops"):
        assert key in m
    for stage in ("describe", "cluster", "coarse", "fine"):
        assert set(m["timing_ms"][stage]) >= {"median", "p95"}
    with (folder / "closures.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0])[:4] == ["query", "match", "score", "accepted"]
    assert len(rows) == m["n_queries"]


def test_loops_are_found(run) -> None:  # type: ignore[no-untyped-def]
    res, _ = run
    assert res.metrics["n_true_loops"] > 100
    assert res.metrics["max_f1"] > 0.7


def test_sequence_matching_beats_single_frame_here(world: PointWorld, run) -> None:  # type: ignore[no-untyped-def]
    res, _ = run
    single = Pipeline.from_config({**CFG, "matcher": {"type": "single_frame",
                                                      "params": {"exclude_recent": 30}},
                                   "search": {"mode": "exhaustive"}})
    base = single.run(world, descriptors=res.descriptors)
    assert base.metrics["max_f1"] <= res.metrics["max_f1"]


def test_a_failed_run_leaves_no_result_folder(world: PointWorld, tmp_path: Path) -> None:
    pipe = Pipeline.from_config(CFG)
    bad = np.full((len(world), pipe.descriptor.dim), np.nan, np.float32)
    with pytest.raises(InputError, match="NaN"):
        pipe.run(world, out=tmp_path, descriptors=bad)
    assert not any(tmp_path.rglob("metrics.json"))
