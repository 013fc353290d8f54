"""``benchmarks/graph_noise.py``'s odometry-step diagnosis: each step's error against the
truth, the odometry with chosen steps taken from the truth, and the loop-free stretch around
a step."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.fixture
def gn(monkeypatch: pytest.MonkeyPatch) -> ModuleType:
    monkeypatch.setattr(sys, "path", [str(BENCH), *sys.path])
    spec = importlib.util.spec_from_file_location("_graph_noise_under_test",
                                                  BENCH / "graph_noise.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, spec.name, module)
    spec.loader.exec_module(module)
    return module


def _drive(n: int, seed: int) -> np.ndarray:
    """A planar drive: 1 m steps turning by random yaw."""
    from seqlpd.slam.drift import planar

    rng = np.random.default_rng(seed)
    poses = [np.eye(4)]
    for _ in range(n - 1):
        poses.append(poses[-1] @ planar(1.0, 0.0, float(rng.normal(0, 0.05))))
    return np.stack(poses)


def test_one_failed_step_is_found_and_mended(gn: ModuleType) -> None:
    truth = _drive(40, 0)
    from seqlpd.slam.drift import planar

    steps = [np.linalg.inv(truth[i]) @ truth[i + 1] for i in range(39)]
    steps[17] = steps[17] @ planar(0.8, 0.3, 0.05)  # a failed registration
    odo = [truth[0]]
    for s in steps:
        odo.append(odo[-1] @ s)
    odometry = np.stack(odo)

    errors = gn.step_errors(odometry, truth)
    assert errors.shape == (39,)
    assert np.flatnonzero(errors > 0.5).tolist() == [17]
    assert np.allclose(np.delete(errors, 17), 0.0, atol=1e-9)
    mended = gn.truth_steps(odometry, truth, np.array([17]))
    assert np.allclose(mended, truth, atol=1e-9)
    assert np.allclose(gn.truth_steps(odometry, truth, np.array([], int)), odometry, atol=1e-9)


def test_loop_free_stretch(gn: ModuleType) -> None:
    loops = [(10, 2, np.eye(4)), (50, 30, np.eye(4))]
    assert gn.loop_free_stretch(12, loops) == (10, 30)
    assert gn.loop_free_stretch(0, loops) == (None, 2)
    assert gn.loop_free_stretch(60, loops) == (50, None)
    assert gn.loop_free_stretch(5, []) == (None, None)


def test_step_departures_match_the_pose_graph(gn: ModuleType) -> None:
    pytest.importorskip("gtsam", reason="the pose graph needs GTSAM: pip install 'seqlpd[slam]'")
    from seqlpd.slam import PoseGraph
    from seqlpd.slam.drift import planar

    rng = np.random.default_rng(1)
    poses = [np.eye(4)]
    for _ in range(11):  # steps of changing length and yaw, so each departs from the last
        poses.append(poses[-1] @ planar(float(rng.uniform(0.5, 1.5)), 0.0,
                                        float(rng.normal(0, 0.05))))
    departures = gn.step_departures(np.stack(poses))
    graph = PoseGraph()
    expected = [0.0]
    for k, pose in enumerate(poses):
        if k >= 2:
            expected.append(graph.step_deviation(np.linalg.inv(poses[k - 1]) @ pose))
        graph.add_pose(pose)
    assert departures.shape == (11,)
    assert departures[1:].min() > 0.0
    np.testing.assert_allclose(departures, expected, atol=1e-12)
