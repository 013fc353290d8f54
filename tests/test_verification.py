"""The small_gicp verifier: recovers known poses (incl. reverse headings), rejects mismatches."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from seqlpd.data.formats import read_points
from seqlpd.plugins.registry import build, get_registry
from seqlpd.verification.gicp import yaw_matrix

pytest.importorskip("small_gicp")
SCAN = Path(__file__).parent / "data" / "kitti00_000000_4096.bin"


def _moved(points: np.ndarray, t_match_query: np.ndarray, seed: int = 0) -> np.ndarray:
    """The scan as seen from a query pose: query points q satisfy T @ q = match points."""
    h = np.c_[points[:, :3], np.ones(len(points))]
    q = (np.linalg.inv(t_match_query) @ h.T).T[:, :3]
    return q + np.random.default_rng(seed).normal(0, 0.02, q.shape)


def _errors(est: np.ndarray, gt: np.ndarray) -> tuple[float, float]:
    d = np.linalg.inv(gt) @ est
    ang = np.degrees(np.arccos(np.clip((np.trace(d[:3, :3]) - 1) / 2, -1, 1)))
    return float(ang), float(np.linalg.norm(est[:3, 3] - gt[:3, 3]))


@pytest.mark.parametrize("yaw_deg", [10.0, 175.0])
def test_recovers_pose_from_heading_seeds(yaw_deg: float) -> None:
    match = read_points(SCAN)
    gt = yaw_matrix(np.radians(yaw_deg))
    gt[:3, 3] = [1.5, -0.8, 0.05]
    v = build("verifier", "gicp")
    res = v.verify(_moved(match, gt), match)
    assert res.accepted and res.fitness > 0.8
    assert res.relative_pose is not None
    rot, trans = _errors(res.relative_pose, gt)
    assert rot < 1.0 and trans < 0.2


def test_given_yaw_is_the_only_seed() -> None:
    match = read_points(SCAN)
    gt = yaw_matrix(np.pi)
    v = build("verifier", "gicp", headings=4)
    assert v.seeds(None) == pytest.approx([0, np.pi / 2, np.pi, 3 * np.pi / 2])
    assert v.verify(_moved(match, gt), match, initial_yaw=np.pi - 0.1).accepted
    # a seed far from the truth converges to a wrong, low-fitness solution
    assert not build("verifier", "gicp", min_inlier_ratio=0.9).verify(
        _moved(match, gt), match, initial_yaw=0.0).accepted


def test_rejects_unrelated_scan() -> None:
    match = read_points(SCAN)
    other = np.random.default_rng(1).uniform(-30, 30, (4096, 3))
    res = build("verifier", "gicp").verify(other, match)
    assert not res.accepted and res.fitness < 0.5


def test_registered_and_lazily_imported() -> None:
    assert "gicp" in get_registry().names("verifier")
    code = ("import sys, seqlpd.verification.gicp; from seqlpd.plugins.registry import build; "
            "build('verifier', 'gicp'); print('small_gicp' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_noop_verifier_keeps_paper_behaviour() -> None:
    res = build("verifier", "none").verify(np.zeros((5, 3)), np.zeros((5, 3)))
    assert res.accepted and res.relative_pose is None


KITTI = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "kitti_scans" / \
    "sequences"


def _kitti(seq: str) -> Any:
    if not (KITTI / seq).is_dir():
        pytest.skip(f"real KITTI scans not found: {KITTI / seq}")
    return build("dataset", "kitti", path=str(KITTI / seq), published_tr=True, partial=True)


def test_real_reverse_revisit_verifies_with_the_true_pose() -> None:
    """Frame 9 of KITTI 00 turned by 180 degrees (a road driven the other way) against
    frame 0, 6.7 m away, both as a map stores them (keep_points, keep_voxel), which is how
    the pipeline verifies; the pose must match the shared poses."""
    from seqlpd.verification.candidates import stride_points

    seq00, seq05 = _kitti("00"), _kitti("05")
    poses = seq00.poses
    turn = yaw_matrix(np.pi)
    query = seq00[9].points[:, :3] @ turn[:3, :3].T
    truth = np.linalg.inv(poses[0]) @ poses[9] @ np.linalg.inv(turn)
    v = build("verifier", "gicp")
    res = v.verify(stride_points(query, 8192, 0.3), stride_points(seq00[0].points, 8192, 0.3))
    assert res.accepted and res.relative_pose is not None
    rot, _ = _errors(res.relative_pose, truth)
    trans = float(np.linalg.norm((np.linalg.inv(truth) @ res.relative_pose)[:3, 3]))
    assert trans < 0.5 and rot < 1.0, (trans, rot)
    other = v.verify(stride_points(seq00[0].points, 8192, 0.3),
                     stride_points(seq05[9].points, 8192, 0.3))
    assert not other.accepted, other.fitness


def test_too_few_points_is_a_rejection_not_a_closure() -> None:
    match = read_points(SCAN)
    res = build("verifier", "gicp").verify(match[:30], match)
    assert not res.accepted and res.relative_pose is None


def test_non_finite_yaw_is_an_error() -> None:
    from seqlpd.errors import InputError

    match = read_points(SCAN)
    with pytest.raises(InputError, match="initial_yaw must be finite"):
        build("verifier", "gicp").verify(match, match, initial_yaw=float("nan"))


def test_remembered_scans_give_the_same_result_and_are_prepared_once(
        monkeypatch: pytest.MonkeyPatch) -> None:
    import pickle

    from seqlpd.verification import gicp

    match = read_points(SCAN)
    gt = yaw_matrix(np.radians(20.0))
    gt[:3, 3] = [1.0, 0.5, 0.0]
    queries = [_moved(match, gt, seed=s) for s in (0, 1)]
    fresh = [build("verifier", "gicp", cache_scans=0).verify(q, match, initial_yaw=0.3)
             for q in queries]
    calls: list[int] = []
    real = gicp.GICPVerifier._prepare
    monkeypatch.setattr(gicp.GICPVerifier, "_prepare",
                        lambda self, xyz, res: calls.append(len(xyz)) or real(self, xyz, res))
    v = build("verifier", "gicp")
    kept = [v.verify(q, match, initial_yaw=0.3) for q in queries]
    for a, b in zip(fresh, kept, strict=True):
        assert a.accepted == b.accepted and a.fitness == b.fitness
        assert a.relative_pose is not None and b.relative_pose is not None
        np.testing.assert_array_equal(a.relative_pose, b.relative_pose)
    # three resolutions per scan: the match scan was prepared for the first query only
    assert len(calls) == 3 * 3
    again = v.verify(queries[0], match, initial_yaw=0.3)
    assert len(calls) == 9 and again.fitness == kept[0].fitness
    # a copy for another process starts empty and still verifies
    copy = pickle.loads(pickle.dumps(v))
    assert copy.verify(queries[1], match, initial_yaw=0.3).fitness == kept[1].fitness
    one = build("verifier", "gicp", cache_scans=1)
    for q in queries:
        one.verify(q, match, initial_yaw=0.3)
    assert len(one._scans) == 1


def test_both_modes_verify_each_query_with_the_points_a_map_stores(monkeypatch: Any) -> None:
    """Offline and online, a query reaches the verifier as the map would store it (not as its
    raw scan), so both sides of a pair are prepared alike and a scan verified as a query is
    recognised again when it is a candidate."""
    from seqlpd.core.verifier import Verification
    from seqlpd.online import LoopDetector
    from seqlpd.pipeline import Pipeline
    from seqlpd.verification.candidates import stride_points
    from seqlpd.verification.gicp import GICPVerifier
    from tests.worlds import PointWorld

    world = PointWorld(n_lap=16, radius=12.0)
    cfg: dict[str, Any] = {
        "name": "stored_query",
        "descriptor": {"type": "m2dp", "params": {"sign_rule": "skew"}},
        "matcher": {"type": "single_frame", "params": {"exclude_recent": 20}},
        "verifier": {"type": "gicp"}, "search": {"mode": "exhaustive"},
        "evaluation": {"radius": 4.0, "min_gap_frames": 20},
        "runtime": {"progress": False, "plots": False},
        "online": {"keep_points": 1500, "keep_voxel": 0.5}}
    calls: list[tuple[np.ndarray, np.ndarray]] = []

    def record(self: Any, query: np.ndarray, match: np.ndarray, initial_yaw: Any = None
               ) -> Verification:
        calls.append((np.array(query), np.array(match)))
        return Verification(False, None, 0.0)

    monkeypatch.setattr(GICPVerifier, "verify", record)
    Pipeline.from_config(cfg).run(world)
    offline, calls = calls, []
    det = LoopDetector.from_config(cfg)
    for i in range(len(world)):
        det.add(world[i].points, timestamp=world[i].timestamp, pose=world[i].pose)
    stored = [stride_points(world[i].points, 1500, 0.5) for i in range(len(world))]
    assert len(offline) > 10 and len(calls) == len(offline)
    for (q_off, m_off), (q_on, m_on) in zip(offline, calls, strict=True):
        np.testing.assert_array_equal(q_off, q_on)
        np.testing.assert_array_equal(m_off, m_on)
        assert len(q_on) <= 1500 < len(world[0].points)
        assert any(q_on.shape == s.shape and np.array_equal(q_on, s) for s in stored)


def test_a_verified_query_needs_its_points() -> None:
    """With a verifier a query by descriptor alone cannot be verified: a clear error naming
    the verifier, not a closure accepted unverified (or an assertion deep inside)."""
    from seqlpd.errors import InputError
    from seqlpd.online import LoopDetector
    from tests.worlds import PointWorld

    world = PointWorld(n_lap=16, radius=12.0)
    det = LoopDetector.from_config(
        {"descriptor": {"type": "m2dp"}, "matcher": {"type": "single_frame",
                                                     "params": {"exclude_recent": 5}},
         "verifier": {"type": "gicp"}, "search": {"mode": "exhaustive"}})
    for i in range(12):
        det.add(world[i].points)
    desc = det.descriptor.describe([world[0].points[:, :3]])[0]
    with pytest.raises(InputError, match="verifier 'gicp' needs the scan"):
        det.query(descriptor=desc)
