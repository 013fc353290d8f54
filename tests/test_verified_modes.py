"""With a verifier, ``seqlpd run`` and ``seqlpd run --online`` give the same closures, each
verified closure carries a relative pose, and pose precision is reported."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from seqlpd.online import LoopDetector
from seqlpd.pipeline import Pipeline
from tests.worlds import PointWorld

pytest.importorskip("small_gicp")
pytestmark = pytest.mark.slow  # GICP on every query: about 30 s

CFG: dict[str, Any] = {
    "name": "verified",
    "descriptor": {"type": "m2dp", "params": {"sign_rule": "skew"}},
    "matcher": {"type": "single_frame", "params": {"exclude_recent": 20}},
    "verifier": {"type": "gicp", "params": {"headings": 4}},
    "search": {"mode": "exhaustive"},
    "evaluation": {"radius": 4.0, "min_gap_frames": 20},
    "runtime": {"progress": False, "plots": False},
    "online": {"keep_points": 4000},
}


@pytest.fixture(scope="module")
def world() -> PointWorld:
    return PointWorld(n_lap=16, radius=12.0)


def test_offline_and_online_give_the_same_verified_closures(world: PointWorld,
                                                            tmp_path: Path) -> None:
    res = Pipeline.from_config({**CFG, "runtime": {"progress": False, "plots": True}}).run(
        world, out=tmp_path)
    det = LoopDetector.from_config(CFG)
    online = []
    for i in range(len(world)):
        f = world[i]
        online += det.add(f.points, timestamp=f.timestamp, pose=f.pose)
    assert len(res.closures) > 5
    assert [(c.query, c.match) for c in res.closures] == [(c.query, c.match) for c in online]
    np.testing.assert_allclose([c.score for c in res.closures], [c.score for c in online],
                               rtol=1e-6)
    np.testing.assert_allclose(np.stack([c.relative_pose for c in res.closures]),
                               np.stack([c.relative_pose for c in online]), atol=1e-6)
    pose = res.metrics["pose"]
    assert pose["n_verified"] == len(res.closures)
    assert 0.0 <= pose["pose_precision"] <= 1.0 and pose["translation_tolerance_m"] == 1.0
    assert res.folder is not None and (res.folder / "verified_closures.csv").is_file()
    assert (res.folder / "pose_errors.png").is_file()


def test_rejected_candidates_leave_no_match(world: PointWorld) -> None:
    strict = {**CFG, "verifier": {"type": "gicp", "params": {"headings": 4,
                                                             "min_inlier_ratio": 1.0}}}
    res = Pipeline.from_config(strict).run(world)
    assert res.closures == []
    assert all(r.best is None and r.score == -np.inf for r in res.results)
