"""``seqlpd run --online`` gives the same closures as feeding the frames by hand."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml
from typer.testing import CliRunner

from seqlpd.cli.main import app
from seqlpd.export import read_closures_csv
from seqlpd.online import LoopDetector
from seqlpd.plugins.registry import build
from tests.online_helpers import M2DP_64, MATCHER
from tests.synthetic import route_with_loops


def _write_drive(folder: Path, n_lap: int = 60) -> None:
    """Scans of a random static world seen from a drive with loops, one .npy per frame."""
    rng = np.random.default_rng(0)
    xy = route_with_loops(n_lap=n_lap, spacing=3.0)
    lo, hi = xy.min(0) - 25, xy.max(0) + 25
    world = np.c_[rng.uniform(lo, hi, (40000, 2)), rng.uniform(0, 4, 40000)]
    folder.mkdir()
    for i, p in enumerate(xy):
        near = world[np.linalg.norm(world[:, :2] - p, axis=1) < 20]
        np.save(folder / f"{i:06d}.npy", (near - [p[0], p[1], 0]).astype(np.float32))


def test_run_online_equals_hand_fed(tmp_path: Path) -> None:
    drive = tmp_path / "drive"
    _write_drive(drive)
    cfg = {"name": "cli_online", "descriptor": {"type": "m2dp", "params": M2DP_64},
           "matcher": {"type": "seqslam", "params": MATCHER},
           "clusterer": {"type": "kmeans_elbow", "params": {"k_min": 2, "k_max": 6,
                                                            "n_candidates": 3}},
           "search": {"mode": "coarse_to_fine", "top_clusters": 2},
           "runtime": {"progress": False, "plots": False}}
    cfg_path = tmp_path / "cfg.yaml"
    cfg_path.write_text(yaml.safe_dump(cfg))
    res = CliRunner().invoke(app, ["run", str(cfg_path), "--data", str(drive), "--out",
                                   str(tmp_path / "out"), "--online", "--threshold", "-0.6"])
    assert res.exit_code == 0, res.output
    cli = read_closures_csv(tmp_path / "out" / "cli_online_online" / "latest" / "closures.csv")

    det = LoopDetector.from_config(cfg, threshold=-0.6)
    ds = build("dataset", "folder", path=str(drive))
    by_hand = []
    for i in range(len(ds)):
        by_hand += det.add(ds[i].points, timestamp=ds[i].timestamp)
    assert len(by_hand) > 10
    assert [(c.query, c.match, c.reverse) for c in cli] == \
        [(c.query, c.match, c.reverse) for c in by_hand]
    np.testing.assert_allclose([c.score for c in cli], [c.score for c in by_hand], rtol=1e-6)


def test_run_online_bad_config_exits_2(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({"descriptor": {"type": "m2dpp"}, "matcher": {"type": "seqslam"},
                                   "search": {"mode": "exhaustive"}}))
    res = CliRunner().invoke(app, ["run", str(bad), "--online"])
    assert res.exit_code == 2
