"""The pose-graph back end: closures correct a drifting trajectory, wrong closures do not
wreck it, bad input leaves the graph unchanged, and the files evo reads are written."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from seqlpd.errors import ConfigError, InputError
from seqlpd.eval.trajectory import ate_by_axis, ate_rmse

pytest.importorskip("gtsam", reason="the pose graph needs GTSAM: pip install 'seqlpd[slam]'")

from seqlpd.slam import PoseGraph
from seqlpd.slam.drift import drifting_odometry
from seqlpd.slam.drift import planar as se2
from seqlpd.slam.pose_graph import LEVEL_SIGMA


def two_laps(seed: int = 0, n_lap: int = 400) -> tuple[np.ndarray, np.ndarray]:
    """Ground truth around a 400 m loop, twice, and odometry that drifts in yaw."""
    a = np.linspace(0, 4 * np.pi, 2 * n_lap, endpoint=False)
    xy = np.c_[80 * np.cos(a), 40 * np.sin(a)]
    yaw = np.arctan2(*np.gradient(xy, axis=0)[:, ::-1].T)
    truth = np.stack([se2(x, y, h) for (x, y), h in zip(xy, yaw, strict=True)])
    return truth, drifting_odometry(truth, seed=seed)


def true_loops(truth: np.ndarray, n_lap: int = 400, every: int = 10) -> list[tuple[int, int]]:
    return [(q, q - n_lap) for q in range(n_lap, len(truth), every)]


def build(odo: np.ndarray, truth: np.ndarray, loops: list[tuple[int, int]],
          wrong: int = 0, seed: int = 1, level_sigma: float | None = None) -> PoseGraph:
    g = PoseGraph(level_sigma=level_sigma)
    for t in odo:
        g.add_pose(t)
    for q, m in loops:
        g.add_loop(q, m, np.linalg.inv(truth[m]) @ truth[q])
    rng = np.random.default_rng(seed)
    for _ in range(wrong):  # closures between unrelated keyframes, with random poses
        m = int(rng.integers(0, len(odo) - 100))
        q = int(rng.integers(m + 50, len(odo)))
        g.add_loop(q, m, se2(*rng.uniform(-20, 20, 2), rng.uniform(-np.pi, np.pi)))
    g.optimize()
    return g


def test_closures_correct_a_drifting_trajectory() -> None:
    truth, odo = two_laps()
    g = build(odo, truth, true_loops(truth))
    before, after = ate_rmse(odo, truth), ate_rmse(g.poses, truth)
    assert before > 5.0, before  # the drift is real
    assert after < before / 5, (before, after)
    assert g.correction > 1.0


@pytest.mark.parametrize("level_sigma", [None, LEVEL_SIGMA])
def test_ten_percent_wrong_closures_do_not_wreck_the_map(level_sigma: float | None) -> None:
    truth, odo = two_laps(seed=3)
    loops = true_loops(truth)
    clean = ate_rmse(build(odo, truth, loops, level_sigma=level_sigma).poses, truth)
    g = build(odo, truth, loops, wrong=len(loops) // 10, level_sigma=level_sigma)
    faulty = ate_rmse(g.poses, truth)
    assert faulty <= 1.1 * clean + 0.05, (clean, faulty)
    assert (g.loop_weights[:len(loops)] > 0.5).all()  # the true ones kept
    assert (g.loop_weights[len(loops):] < 0.5).all()  # the wrong ones rejected


def test_bad_input_is_named_and_leaves_the_graph_unchanged() -> None:
    _, odo = two_laps(n_lap=60)
    g = PoseGraph()
    for t in odo[:50]:
        g.add_pose(t)
    n_factors, n_loops = g.graph.size(), len(g.loops)
    sheared = np.eye(4)
    sheared[0, 1] = 0.5
    with pytest.raises(InputError, match=r"keyframe 50.*not rigid"):
        g.add_pose(sheared)
    with pytest.raises(InputError, match=r"keyframe 70 does not exist.*0\.\.49"):
        g.add_loop(70, 3, np.eye(4))
    with pytest.raises(InputError, match=r"10->40 points to a keyframe at or after"):
        g.add_loop(10, 40, np.eye(4))
    with pytest.raises(InputError, match=r"loop 30->3.*not rigid"):
        g.add_loop(30, 3, 2 * np.eye(4))
    with pytest.raises(InputError, match="integer index"):
        g.add_loop(30.0, 3, np.eye(4))  # type: ignore[arg-type]
    assert (len(g), g.graph.size(), len(g.loops)) == (50, n_factors, n_loops)


def test_writes_the_files_evo_reads(tmp_path: Path) -> None:
    truth, odo = two_laps(n_lap=60)
    g = build(odo, truth, true_loops(truth, n_lap=60))
    paths = g.write(tmp_path / "slam", timestamps=np.arange(len(odo)) * 0.1)
    kitti = np.loadtxt(paths["corrected_kitti"]).reshape(-1, 3, 4)
    np.testing.assert_allclose(kitti, g.poses[:, :3], atol=1e-6)
    tum = np.loadtxt(paths["odometry_tum"])
    assert tum.shape == (len(odo), 8)
    np.testing.assert_allclose(tum[:, 1:4], odo[:, :3, 3], atol=1e-6)
    from seqlpd.export.g2o import read_g2o

    graph = read_g2o(paths["graph_g2o"])
    assert len(graph.vertices) == len(odo)
    assert len(graph.edges) == len(odo) - 1 + len(g.loops)


def test_ate_is_zero_for_a_moved_copy_and_refuses_mismatched_shapes() -> None:
    truth, odo = two_laps(n_lap=30)
    moved = se2(5.0, -3.0, 0.7) @ truth
    assert ate_rmse(moved, truth) < 1e-9
    lifted = truth.copy()
    lifted[:, 2, 3] += np.linspace(0.0, 2.0, len(truth))  # height drift only
    axes = ate_by_axis(lifted, truth)
    assert axes["vertical"] > 0.3 and axes["planar"] < 0.2 * axes["vertical"]
    assert abs(np.hypot(axes["planar"], axes["vertical"]) - ate_rmse(lifted, truth)) < 1e-9
    with pytest.raises(InputError, match="equal length"):
        ate_rmse(odo[:10], truth)


def _pitched(angle: float) -> np.ndarray:
    t = np.eye(4)
    c, s = np.cos(angle), np.sin(angle)
    t[[0, 0, 2, 2], [0, 2, 0, 2]] = c, s, -s, c
    return t


def test_the_level_prior_removes_height_drift_between_revisits() -> None:
    """Odometry that also pitches a little each step climbs out of a flat world where no
    loop pins it; the level prior keeps it down, while loops still fix the plane."""
    truth, odo = two_laps(seed=4)
    rng = np.random.default_rng(4)
    pitched = [odo[0]]
    for i in range(1, len(odo)):  # the same planar drift, plus a pitch bias and noise
        rel = np.linalg.inv(odo[i - 1]) @ odo[i]
        pitched.append(pitched[-1] @ rel @ _pitched(2e-3 + rng.normal(0.0, 5e-4)))
    odo = np.stack(pitched)
    loops = true_loops(truth, every=40)
    free, level = build(odo, truth, loops), build(odo, truth, loops, level_sigma=LEVEL_SIGMA)
    assert ate_by_axis(odo, truth)["vertical"] > 1.0  # the climb is real
    v_free = ate_by_axis(free.poses, truth)["vertical"]
    v_level = ate_by_axis(level.poses, truth)["vertical"]
    assert v_level < v_free / 3, (v_free, v_level)
    planar = ate_by_axis(level.poses, truth)["planar"]
    assert planar < 1.5 * ate_by_axis(free.poses, truth)["planar"]


def test_the_level_prior_takes_a_tilted_mount() -> None:
    """A sensor mounted pitched by 0.2 rad keeps its tilt once ``up_axis`` says where up is
    in its frame: the true trajectory is left where it is."""
    truth, _ = two_laps(n_lap=100)
    mounted = np.stack([t @ _pitched(-0.2) for t in truth])
    up = _pitched(-0.2)[:3, :3].T @ [0.0, 0.0, 1.0]
    g = PoseGraph(level_sigma=0.05, up_axis=tuple(up))
    for t in mounted:
        g.add_pose(t)
    g.add_loop(150, 50, np.linalg.inv(mounted[50]) @ mounted[150])
    np.testing.assert_allclose(g.optimize(), mounted, atol=1e-6)
    with pytest.raises(ConfigError, match="up_axis must be a finite non-zero vector"):
        PoseGraph(level_sigma=0.05, up_axis=(0.0, 0.0, 0.0))


def hilly_laps(n_lap: int = 400) -> np.ndarray:
    """Ground truth around the same 400 m loop, twice, over two 6 m hills per lap; the
    sensor pitches with the road."""
    a = np.linspace(0, 4 * np.pi, 2 * n_lap, endpoint=False)
    xyz = np.c_[80 * np.cos(a), 40 * np.sin(a), 3 * np.cos(2 * a)]
    d = np.gradient(xyz, axis=0)
    yaw = np.arctan2(d[:, 1], d[:, 0])
    slope = np.arctan2(d[:, 2], np.hypot(d[:, 0], d[:, 1]))
    out = []
    for p, h, s in zip(xyz, yaw, slope, strict=True):
        t = se2(p[0], p[1], h) @ _pitched(-s)
        t[2, 3] = p[2]
        out.append(t)
    return np.stack(out)


def _tilting(odo: np.ndarray, bias: float, noise: float, seed: int) -> np.ndarray:
    """The odometry with a pitch error composed onto every step."""
    rng = np.random.default_rng(seed)
    out = [odo[0]]
    for i in range(1, len(odo)):
        rel = np.linalg.inv(odo[i - 1]) @ odo[i]
        out.append(out[-1] @ rel @ _pitched(bias + rng.normal(0.0, noise)))
    return np.stack(out)


def _graph(odo: np.ndarray, truth: np.ndarray, loops: list[tuple[int, int]],
           **params: float) -> PoseGraph:
    g = PoseGraph(**params)
    for t in odo:
        g.add_pose(t)
    for q, m in loops:
        g.add_loop(q, m, np.linalg.inv(truth[m]) @ truth[q])
    g.optimize()
    return g


def test_the_loops_measure_how_fast_the_odometry_tilts() -> None:
    # a straight drive with a pitch bias of 1e-4 rad per keyframe: loops 100 keyframes
    # apart see the odometry tilted by 0.01 rad, 1e-3 per square root of a keyframe
    truth = np.stack([se2(float(i), 0.0, 0.0) for i in range(300)])
    odo = _tilting(truth, 1e-4, 0.0, seed=0)
    g = _graph(odo, truth, [(q, q - 100) for q in range(100, 300, 20)])
    assert g.odometry_tilt_rate == pytest.approx(1e-3, rel=1e-6)
    assert PoseGraph().odometry_tilt_rate is None


def test_the_level_prior_is_dropped_for_an_odometry_that_hardly_tilts() -> None:
    """On hills, the prior flattens the road. Once the loops show the odometry tilting
    slower than ``level_min_drift`` it is dropped, and the hills stay; an odometry that
    tilts faster keeps it, with the same result as without the threshold."""
    truth = hilly_laps()
    loops = true_loops(truth, every=40)
    threshold = 4e-4  # radians per square root of a keyframe
    good = _tilting(drifting_odometry(truth, yaw_bias=1e-4, yaw_noise=5e-5, seed=3), 1e-5,
                    2e-5, seed=3)
    fixed = _graph(good, truth, loops, level_sigma=0.05)
    gated = _graph(good, truth, loops, level_sigma=0.05, level_min_drift=threshold)
    assert gated.odometry_tilt_rate is not None and gated.odometry_tilt_rate < threshold
    assert gated.level_sigma_in_use is None and fixed.level_sigma_in_use == 0.05
    v_fixed = ate_by_axis(fixed.poses, truth)["vertical"]
    v_gated = ate_by_axis(gated.poses, truth)["vertical"]
    assert v_fixed > 1.0, v_fixed  # the fixed prior flattens the hills
    assert v_gated < v_fixed / 10, (v_fixed, v_gated)
    np.testing.assert_allclose(gated.poses, _graph(good, truth, loops).poses, atol=1e-6)
    bad = _tilting(drifting_odometry(truth, seed=3), 2e-3, 5e-4, seed=3)
    kept = _graph(bad, truth, loops, level_sigma=0.05, level_min_drift=threshold)
    assert kept.level_sigma_in_use == 0.05
    np.testing.assert_allclose(kept.poses, _graph(bad, truth, loops, level_sigma=0.05).poses,
                               atol=1e-6)


def _failed_step(odo: np.ndarray, at: int, jump: float) -> np.ndarray:
    """``odo`` with the step into keyframe ``at`` off by ``jump`` metres sideways, as a
    failed registration's is; every later pose carries the error on."""
    rel = [np.linalg.inv(odo[i - 1]) @ odo[i] for i in range(1, len(odo))]
    rel[at - 1] = rel[at - 1] @ se2(0.0, jump, 0.0)
    out = [odo[0]]
    for r in rel:
        out.append(out[-1] @ r)
    return np.stack(out)


def test_step_deviation_is_the_departure_from_constant_velocity() -> None:
    g = PoseGraph()
    assert g.step_deviation(np.eye(4)) is None
    g.add_pose(se2(0, 0, 0))
    assert g.step_deviation(se2(1, 0, 0)) is None  # no step before it yet
    g.add_pose(se2(1, 0, 0))
    assert g.step_deviation(se2(1, 0, 0)) == pytest.approx(0.0)
    assert g.step_deviation(se2(1, 0.7, 0)) == pytest.approx(0.7)


def test_a_failed_registration_stays_at_its_edge_with_odometry_deviation() -> None:
    truth, _ = two_laps()
    clean = drifting_odometry(truth, yaw_bias=0.0, seed=3)
    loops = true_loops(truth, every=100)  # 100 keyframes with no loop around the failure

    def ate(odo: np.ndarray, ref: float | None) -> float:
        g = PoseGraph(level_sigma=None, odometry_deviation=ref)
        for t in odo:
            g.add_pose(t)
        for q, m in loops:
            g.add_loop(q, m, np.linalg.inv(truth[m]) @ truth[q])
        g.optimize()
        return ate_rmse(g.poses, truth)

    failed = _failed_step(clean, at=650, jump=3.0)
    base = ate(clean, None)
    assert ate(clean, 0.3) == pytest.approx(base, abs=1e-3)  # no failure: nothing changes
    assert ate(failed, None) > 2 * base  # same sigmas everywhere: the error spreads
    widened = ate(failed, 0.3)
    assert widened < base + 0.05, (base, widened)


def test_odometry_deviation_must_be_positive() -> None:
    with pytest.raises(ConfigError, match="odometry_deviation"):
        PoseGraph(odometry_deviation=0.0)


def test_odometry_deviation_applies_only_to_an_odometry_that_hardly_tilts() -> None:
    """With ``deviation_max_drift``, the widened edges are used while the loops show the
    odometry tilting slower than it, and a fast-tilting odometry keeps uniform edges: the
    same poses as without ``odometry_deviation``."""
    truth = hilly_laps()
    loops = true_loops(truth, every=40)
    gate = {"odometry_deviation": 0.3, "deviation_max_drift": 4e-4}
    good = _failed_step(_tilting(drifting_odometry(truth, yaw_bias=1e-4, yaw_noise=5e-5,
                                                   seed=3), 1e-5, 2e-5, seed=3),
                        at=650, jump=3.0)
    slow = _graph(good, truth, loops, **gate)
    assert slow.odometry_deviation_in_use
    np.testing.assert_allclose(
        slow.poses, _graph(good, truth, loops, odometry_deviation=0.3).poses, atol=1e-9)
    bad = _tilting(drifting_odometry(truth, seed=3), 2e-3, 5e-4, seed=3)
    fast = _graph(bad, truth, loops, **gate)
    assert not fast.odometry_deviation_in_use
    assert fast.odometry_tilt_rate is not None and fast.odometry_tilt_rate > 4e-4
    np.testing.assert_allclose(fast.poses, _graph(bad, truth, loops).poses, atol=1e-9)
    assert not PoseGraph(**gate).odometry_deviation_in_use  # no loops yet: no rate


def test_g2o_file_carries_the_graphs_sigmas(tmp_path: Path) -> None:
    """Odometry and loop edges are written with 1/sigma^2 (translation first), a widened
    edge with its widened sigmas, so an optimiser reading the file weighs them as seqlpd."""
    from seqlpd.export.g2o import read_g2o

    truth, odo = two_laps()
    g = _graph(_failed_step(odo, at=650, jump=3.0), truth, true_loops(truth, every=100),
               level_sigma=None, odometry_deviation=0.25)
    assert g.odometry_deviation_in_use
    graph = read_g2o(g.write(tmp_path)["graph_g2o"])
    p = g.params
    plain = np.diag([p.odometry_translation_sigma ** -2] * 3
                    + [p.odometry_rotation_sigma ** -2] * 3)
    odometry = {(i, j): info for i, j, _, info in graph.edges if j == i + 1}
    np.testing.assert_allclose(odometry[(10, 11)], plain)
    # widened: sigmas times (deviation / 0.25)^2, and the deviation is about the 3 m jump
    assert odometry[(649, 650)][0, 0] < plain[0, 0] / 10_000
    loop = np.diag([p.loop_translation_sigma ** -2] * 3 + [p.loop_rotation_sigma ** -2] * 3)
    loops = [info for i, j, _, info in graph.edges if j != i + 1]
    assert len(loops) == len(g.loops)
    np.testing.assert_allclose(loops[0], loop)
    empty = read_g2o(PoseGraph().write(tmp_path / "empty")["graph_g2o"])
    assert (empty.vertices, empty.edges) == ({}, [])
