"""Scan folders, reader guessing, the kiss-icp adapter and the plugin registration."""

from __future__ import annotations

import sys
import types
from pathlib import Path

import numpy as np
import pytest

from seqlpd.data.folder import ScanFolder
from seqlpd.data.kiss import KissDataset
from seqlpd.data.open import guess_reader, open_dataset
from seqlpd.data.poses import write_kitti_poses
from seqlpd.errors import DataError
from seqlpd.plugins.registry import get_registry

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data"


def _folder(root: Path, n: int = 3, ext: str = "npy") -> Path:
    root.mkdir()
    for i in range(n):
        pts = np.full((10 + i, 3), float(i))
        if ext == "npy":
            np.save(root / f"{i:04d}.npy", pts)
        else:
            np.c_[pts, np.zeros(len(pts))].astype(np.float32).tofile(root / f"{i:04d}.bin")
    return root


def test_folder_with_poses(tmp_path: Path) -> None:
    root = _folder(tmp_path / "scans")
    poses = np.tile(np.eye(4), (3, 1, 1))
    poses[:, 0, 3] = [0.0, 1.0, 2.0]
    write_kitti_poses(tmp_path / "poses.txt", poses)
    ds = ScanFolder(path=str(root), poses=str(tmp_path / "poses.txt"))
    assert len(ds) == 3 and ds[2].points.shape == (12, 3)
    assert ds[2].points[0, 0] == 2.0
    np.testing.assert_allclose(ds.poses, poses)
    write_kitti_poses(tmp_path / "short.txt", poses[:2])
    with pytest.raises(DataError, match=r"short\.txt: 2 poses but 3 scans"):
        ScanFolder(path=str(root), poses=str(tmp_path / "short.txt"))


def test_folder_of_mixed_formats(tmp_path: Path) -> None:
    root = _folder(tmp_path / "m")
    np.zeros((2, 4), np.float32).tofile(root / "x.bin")
    with pytest.raises(DataError, match=r"scans of several formats \(1 \.bin, 3 \.npy\)"):
        ScanFolder(path=str(root))
    assert len(ScanFolder(path=str(root), extension="npy")) == 3


def test_guessing(tmp_path: Path) -> None:
    assert guess_reader(_folder(tmp_path / "f", ext="bin")) == "folder"
    (tmp_path / "k" / "velodyne").mkdir(parents=True)
    assert guess_reader(tmp_path / "k") == "kitti"
    (tmp_path / "empty").mkdir()
    with pytest.raises(DataError, match="cannot tell the dataset format"):
        guess_reader(tmp_path / "empty")
    with pytest.raises(DataError, match="no such file"):
        open_dataset(tmp_path / "nope")
    ds = open_dataset("folder", path=str(tmp_path / "f"))
    assert isinstance(ds, ScanFolder)


def test_real_lidar_iris_folder() -> None:
    path = SHARED / "lidar_iris"
    if not path.is_dir():
        pytest.skip(f"real data not found at {path}")
    ds = open_dataset(path)
    assert isinstance(ds, ScanFolder) and len(ds) == 2
    assert all(20000 < len(f.points) < 32000 for f in ds)


def test_registered() -> None:
    names = get_registry().names("dataset")
    assert {"kitti", "folder", "pnv_run", "kiss"} <= set(names)


def test_kiss_missing_gives_install_hint(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "kiss_icp", None)
    monkeypatch.setitem(sys.modules, "kiss_icp.datasets", None)
    with pytest.raises(DataError, match=r"needs kiss-icp: pip install 'seqlpd\[kiss\]'"):
        KissDataset(path="x.bag", dataloader="rosbag")


def test_kiss_adapter_over_a_loader(monkeypatch: pytest.MonkeyPatch) -> None:
    class Loader:
        def __init__(self, data_dir: Path, **kwargs: object) -> None:
            self.gt_poses = np.tile(np.eye(4), (2, 1, 1))

        def __len__(self) -> int:
            return 2

        def __getitem__(self, i: int) -> tuple[np.ndarray, np.ndarray]:
            pts = np.ones((5, 3)) * i
            pts[0] = np.nan
            return pts, np.array([])

    mod = types.ModuleType("kiss_icp.datasets")
    mod.available_dataloaders = lambda: ["rosbag", "generic"]  # type: ignore[attr-defined]
    mod.dataset_factory = lambda dataloader, data_dir, **kw: Loader(data_dir)  # type: ignore
    monkeypatch.setitem(sys.modules, "kiss_icp", types.ModuleType("kiss_icp"))
    monkeypatch.setitem(sys.modules, "kiss_icp.datasets", mod)
    ds = KissDataset(path="run.bag", dataloader="rosbag")
    assert len(ds) == 2 and ds[1].points.shape == (4, 3) and ds.poses is not None
    with pytest.raises(DataError, match="no dataloader 'nclt_x'; available: generic, rosbag"):
        KissDataset(path="run.bag", dataloader="nclt_x")
