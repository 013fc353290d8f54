"""Drives along the real KITTI trajectories keep their loop structure."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from seqlpd.errors import DataError
from seqlpd.sim.scene import build_scene
from seqlpd.sim.trajectory import load_kitti_trajectory

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
POSES = DATA / "kitti_poses"


def _poses(seq: str) -> Path:
    path = POSES / f"{seq}.txt"
    if not path.is_file():
        pytest.skip(f"real KITTI poses not found at {path}")
    return path


def _revisit_headings(poses: np.ndarray, radius: float = 4.0, gap: int = 50) -> np.ndarray:
    """Heading difference (deg) of every frame pair within ``radius`` m, ``gap`` frames apart."""
    from scipy.spatial import cKDTree

    xy = poses[:, :2, 3]
    yaw = np.arctan2(poses[:, 1, 0], poses[:, 0, 0])
    pairs = cKDTree(xy).query_pairs(radius, output_type="ndarray")
    pairs = pairs[np.abs(pairs[:, 0] - pairs[:, 1]) > gap]
    return np.degrees(np.abs(np.angle(np.exp(1j * (yaw[pairs[:, 0]] - yaw[pairs[:, 1]])))))


@pytest.fixture(scope="module")
def scene08():  # type: ignore[no-untyped-def]
    return build_scene(0, 0, trajectory=_poses("08"))


def test_kitti08_drive_revisits_only_in_reverse(scene08) -> None:  # type: ignore[no-untyped-def]
    dh = _revisit_headings(scene08.poses)
    assert (dh > 150).sum() > 500
    assert (dh < 30).sum() < 0.02 * len(dh)
    assert scene08.visits.max() >= 1


def test_kitti00_drive_revisits_in_the_same_direction() -> None:
    scene = build_scene(0, 0, trajectory=_poses("00"))
    dh = _revisit_headings(scene.poses)
    assert (dh < 30).sum() > 1000
    # x, y and orientation are the real LiDAR poses; only z is re-seated on the terrain
    real, _ = load_kitti_trajectory(_poses("00"))
    np.testing.assert_allclose(scene.poses[:, :3, :3], real[:, :3, :3])
    np.testing.assert_allclose(scene.poses[:, :2, 3], real[:, :2, 3])
    assert np.median(np.abs(scene.poses[:, 2, 3] - real[:, 2, 3])) < 0.1


def test_reverse_revisit_scans_see_the_same_street(scene08) -> None:  # type: ignore[no-untyped-def]
    from scipy.spatial import cKDTree

    xy = scene08.poses[:, :2, 3]
    yaw = np.arctan2(scene08.poses[:, 1, 0], scene08.poses[:, 0, 0])
    pairs = cKDTree(xy).query_pairs(3.0, output_type="ndarray")
    pairs = pairs[np.abs(pairs[:, 0] - pairs[:, 1]) > 200]
    rev = pairs[np.cos(yaw[pairs[:, 0]] - yaw[pairs[:, 1]]) < -0.9]
    i, j = (int(v) for v in rev[len(rev) // 2])
    world_pts = []
    for k in (i, j):
        pts = scene08.render(k)[:, :3].astype(np.float64)
        world_pts.append(pts @ scene08.poses[k, :3, :3].T + scene08.poses[k, :3, 3])
    # most points of the later scan lie within 0.5 m of the earlier one's, in the world frame
    d, _ = cKDTree(world_pts[0]).query(world_pts[1])
    assert np.mean(d < 0.5) > 0.5


def test_bad_trajectory_files_are_named(tmp_path: Path) -> None:
    bad = tmp_path / "poses.txt"
    bad.write_text("1 2 3\n4 5 6\n")
    with pytest.raises(DataError, match=r"poses\.txt"):
        load_kitti_trajectory(bad)
    with pytest.raises(DataError, match="not found"):
        load_kitti_trajectory(tmp_path / "missing.txt")
