"""KITTI odometry reader: pose conversion, real scans, and its bad inputs."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from seqlpd.data.kitti import KittiOdometry
from seqlpd.data.poses import PUBLISHED_TR, write_kitti_poses
from seqlpd.errors import DataError

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data"
TR = np.eye(4)
TR[:3, :] = np.asarray(PUBLISHED_TR["00"]).reshape(3, 4)


def make_sequence(root: Path, n: int = 4, *, calib: bool = True, n_poses: int | None = None
                  ) -> tuple[Path, np.ndarray]:
    """A tiny KITTI sequence folder; returns it and the LiDAR poses it encodes."""
    (root / "velodyne").mkdir(parents=True)
    rng = np.random.default_rng(0)
    lidar = np.tile(np.eye(4), (n, 1, 1))
    for i in range(n):
        lidar[i, :3, :3] = Rotation.from_euler("z", 0.2 * i).as_matrix()
        lidar[i, :3, 3] = [2.0 * i, 0.5 * i, 0.1 * i]
        rng.normal(size=(50, 4)).astype(np.float32).tofile(root / "velodyne" / f"{i:06d}.bin")
    cam = TR @ lidar @ np.linalg.inv(TR)
    write_kitti_poses(root / "poses.txt", cam[: n if n_poses is None else n_poses])
    (root / "times.txt").write_text("".join(f"{0.1 * i:.6e}\n" for i in range(n)))
    if calib:
        tr = " ".join(f"{v:.12e}" for v in TR[:3].ravel())
        (root / "calib.txt").write_text(f"P0: {' '.join(['0'] * 12)}\nTr: {tr}\n")
    return root, lidar


def test_camera_poses_become_lidar_poses(tmp_path: Path) -> None:
    root, lidar = make_sequence(tmp_path / "00")
    ds = KittiOdometry(path=str(root))
    assert len(ds) == 4
    np.testing.assert_allclose(ds.poses, lidar, atol=1e-8)
    f = ds[-1]
    assert f.index == 3 and f.points.shape == (50, 4) and f.points.dtype == np.float32
    assert f.timestamp == pytest.approx(0.3)
    np.testing.assert_allclose(f.pose, lidar[3], atol=1e-8)
    with pytest.raises(IndexError):
        ds[4]


def test_missing_calib(tmp_path: Path) -> None:
    root, _ = make_sequence(tmp_path / "00", calib=False)
    with pytest.raises(DataError, match=r"00/calib\.txt: missing calib\.txt"):
        KittiOdometry(path=str(root))


def test_pose_count_mismatch(tmp_path: Path) -> None:
    root, _ = make_sequence(tmp_path / "00", n_poses=3)
    with pytest.raises(DataError, match=r"poses\.txt: 3 poses but 4 scans"):
        KittiOdometry(path=str(root))


def test_truncated_and_empty_scans(tmp_path: Path) -> None:
    root, _ = make_sequence(tmp_path / "00")
    f = root / "velodyne" / "000002.bin"
    f.write_bytes(f.read_bytes()[:-3])
    with pytest.raises(DataError, match=r"000002\.bin: truncated scan: 797 bytes"):
        KittiOdometry(path=str(root))
    f.write_bytes(b"")
    with pytest.raises(DataError, match=r"000002\.bin: empty scan"):
        KittiOdometry(path=str(root))


def test_nan_points_counted(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    root, _ = make_sequence(tmp_path / "00")
    pts = np.ones((20, 4), np.float32)
    pts[:3, 1] = np.nan
    pts.tofile(root / "velodyne" / "000001.bin")
    with caplog.at_level(logging.WARNING):
        frame = KittiOdometry(path=str(root))[1]
    assert frame.points.shape == (17, 4)
    assert "000001.bin: dropped 3 of 20 points" in caplog.text


def _real(seq: str) -> Path:
    path = SHARED / "kitti_scans" / "sequences" / seq
    if not path.is_dir():
        pytest.skip(f"real data not found at {path}")
    return path


def test_real_calib_without_tr_needs_explicit_choice() -> None:
    with pytest.raises(DataError, match=r"no 'Tr:' line.*published_tr=true"):
        KittiOdometry(path=str(_real("00")))
    with pytest.raises(DataError, match=r"4541 timestamps but 10 scans.*partial=true"):
        KittiOdometry(path=str(_real("00")), published_tr=True)


@pytest.mark.parametrize("seq", ["00", "05"])
def test_real_scans_lie_along_the_path(seq: str) -> None:
    """Frames 0-9, moved by their LiDAR poses, overlap frame 0; unmoved, they do not."""
    ds = KittiOdometry(path=str(_real(seq)), published_tr=True, partial=True)
    assert len(ds) == 10
    poses = ds.poses
    assert poses is not None
    # LiDAR frame: the car drives along its own x axis, and z stays up.
    step = np.linalg.inv(poses[0]) @ poses[9]
    assert step[0, 3] > 5.0 and abs(step[1, 3]) < 0.2 * step[0, 3]
    assert poses[:, 2, 2].min() > 0.99
    rng = np.random.default_rng(0)

    def near(pts: np.ndarray) -> np.ndarray:
        # Off the ground: a flat road looks the same wherever the car is on it.
        return pts[(np.linalg.norm(pts[:, :2], axis=1) < 30) & (pts[:, 2] > -1.2)]

    ref = near(ds[0].points[:, :3])
    tree = cKDTree(ref)
    for i in (3, 6, 9):
        pts = near(ds[i].points[:, :3])
        pts = pts[rng.choice(len(pts), 3000, replace=False)]
        rel = np.linalg.inv(poses[0]) @ poses[i]
        moved = pts @ rel[:3, :3].T + rel[:3, 3]
        aligned = np.median(tree.query(moved)[0])
        unmoved = np.median(tree.query(pts)[0])
        assert aligned < 0.12, (i, aligned)
        assert unmoved > 2.0 * aligned, (i, aligned, unmoved)
