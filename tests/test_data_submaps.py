"""Submaps: single scans cut to N points and the streaming PointNetVLAD recipe."""

from __future__ import annotations

import hashlib
import logging
from pathlib import Path

import numpy as np
import pytest

from seqlpd.core.dataset import Dataset
from seqlpd.data.submaps import (
    _voxel_keys,
    canonical_order,
    canonical_yaw,
    cut_scan,
    downsample_to,
    pointnetvlad_submaps,
    remove_ground,
    voxel_count,
    voxel_downsample,
)
from seqlpd.types import Frame


def test_cut_scan_is_deterministic_and_exact() -> None:
    pts = np.random.default_rng(0).normal(size=(10000, 4)).astype(np.float32)
    a, b = cut_scan(pts, 4096, seed=3), cut_scan(pts, 4096, seed=3)
    np.testing.assert_array_equal(a, b)
    assert a.shape == (4096, 4) and len(np.unique(a, axis=0)) == 4096
    assert not np.array_equal(a, cut_scan(pts, 4096, seed=4))


@pytest.mark.parametrize("yaw", [0.3, np.pi / 2, np.pi, -2.5])
def test_canonical_yaw_undoes_any_heading_and_never_mirrors(yaw: float) -> None:
    rng = np.random.default_rng(2)
    pts = rng.normal(size=(400, 3)) * [6.0, 2.0, 1.0] + [3.0, -1.0, 0.0]
    pts[:, 0] += np.abs(rng.normal(size=400)) * 4.0
    c, s = np.cos(yaw), np.sin(yaw)
    turned = pts @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]).T

    def centred(x: np.ndarray) -> np.ndarray:
        return x - x.mean(axis=0)

    a, b = canonical_yaw(pts), canonical_yaw(turned)
    np.testing.assert_allclose(centred(a), centred(b), atol=1e-9)
    np.testing.assert_allclose(a.mean(axis=0), pts.mean(axis=0), atol=1e-9)  # turned in place
    np.testing.assert_array_equal(a[:, 2], pts[:, 2])
    xy = centred(a)[:, :2]
    cov = xy.T @ xy
    assert abs(cov[0, 1]) < 1e-6 * cov[0, 0] and cov[0, 0] > cov[1, 1]   # major axis is x
    assert np.sum(xy[:, 0] ** 3) > 0
    # A rotation keeps the handedness: the signed area of any triangle is unchanged.
    def area(x: np.ndarray) -> float:
        u, v = x[1, :2] - x[0, :2], x[2, :2] - x[0, :2]
        return float(u[0] * v[1] - u[1] * v[0])

    assert area(a[:3]) == pytest.approx(area(pts[:3]))


def test_cut_scan_with_too_few_points_says_so(caplog: pytest.LogCaptureFixture) -> None:
    pts = np.arange(300, dtype=np.float32).reshape(100, 3)
    with caplog.at_level(logging.WARNING):
        out = cut_scan(pts, 256)
    assert out.shape == (256, 3) and len(np.unique(out, axis=0)) == 100
    assert "fewer than 256" in caplog.text


def _street(rng: np.random.Generator, n: int = 20000) -> np.ndarray:
    ground = np.c_[rng.uniform(-30, 30, (n, 2)), -1.73 + 0.01 * rng.normal(size=n)]
    walls = np.c_[rng.uniform(-30, 30, n // 4), np.full(n // 4, 8.0), rng.uniform(-1.7, 4, n // 4)]
    return np.r_[ground, walls]


def test_ransac_ground_removal() -> None:
    pts = _street(np.random.default_rng(1))
    out = remove_ground(pts, "ransac")
    wall = out[:, 1] == 8.0
    assert (~wall).sum() < 20  # the road is gone
    assert wall.sum() > 0.9 * 5000  # the wall stays (but for its foot)


def test_downsample_to_exactly_n() -> None:
    pts = np.random.default_rng(2).uniform(-20, 20, (50000, 3))
    out = downsample_to(pts, 4096)
    assert out.shape == (4096, 3)


@pytest.mark.parametrize("kind", ["scan", "grid", "nan"])
def test_canonical_order_is_lexsort(kind: str) -> None:
    """The same permutation as the three-key lexsort, ties (equal x, -0.0 against 0.0,
    duplicate rows) and NaN included, so prepared clouds are what they were."""
    rng = np.random.default_rng(8)
    if kind == "scan":
        pts = rng.normal(0, 20, (20000, 3)).astype(np.float32).astype(np.float64)
        pts[::97, 0] = pts[1::97, 0][: len(pts[::97])]  # some equal x
    else:
        pts = rng.integers(-3, 3, (3000, 3)).astype(np.float64)
        pts[rng.random(3000) < 0.2, 0] = -0.0
        if kind == "nan":
            pts[::50, 1] = np.nan
    np.testing.assert_array_equal(canonical_order(pts), np.lexsort(pts.T[::-1]))


@pytest.mark.parametrize("voxel", [5e-5, 0.05, 0.3, 1.0, 2.7, 40.0])  # all three key paths
def test_voxel_count_is_the_size_of_the_downsampled_cloud(voxel: float) -> None:
    # off-grid offsets and negative coordinates, where floor and the bounds could disagree
    pts = np.random.default_rng(5).uniform(-13.3, 7.9, (3000, 3)) + np.array([-100.0, 0.37, 1e3])
    n = voxel_downsample(pts, voxel).shape[0]
    # the count's float keys against the integer keys voxel_downsample groups by
    assert voxel_count(pts, voxel) == np.unique(_voxel_keys(pts, voxel)).size == n
    assert voxel_count(pts[:1], voxel) == 1


@pytest.mark.parametrize(("n", "digest"), [
    (512, "dd47a0e03bd2949389e879f72749724f1994eb1a4add9e7bd6c83984a8959380"),
    (4096, "470394e0d81000be590638066fbefc2de4f82aafeda7ba721763ff30a4fbd7df")])
def test_downsample_to_gives_the_cloud_the_shipped_weights_were_trained_on(
        n: int, digest: str) -> None:
    """The count-only voxel search must choose the voxel that the search computing every
    centroid chose (the digests are its output): a checkpoint sees its training input."""
    rng = np.random.default_rng(6)
    pts = np.r_[rng.uniform(-40, 40, (15000, 3)) * [1, 1, 0.1],
                rng.normal(size=(3000, 3)) * [2, 2, 1] + [10, -5, 1]]
    out = downsample_to(pts, n, seed=1)
    assert out.shape == (n, 3)
    assert hashlib.sha256(out.tobytes()).hexdigest() == digest


class _Drive(Dataset):
    """A straight 40 m drive past a wall, one scan per metre."""

    name = "drive_test"

    def __init__(self) -> None:
        super().__init__()
        self._poses = np.tile(np.eye(4), (41, 1, 1))
        self._poses[:, 0, 3] = np.arange(41.0)
        self.loaded = 0

    def __len__(self) -> int:
        return 41

    def __getitem__(self, i: int) -> Frame:
        self.loaded += 1
        rng = np.random.default_rng(i)
        pts = _street(rng, 4000)  # a fresh street sample around the car
        return Frame(i, pts.astype(np.float32), pose=self._poses[i])

    @property
    def poses(self) -> np.ndarray:
        return self._poses


def test_pointnetvlad_submaps_recipe() -> None:
    ds = _Drive()
    subs = list(pointnetvlad_submaps(ds, length=20.0, stride=10.0, seed=0))
    assert ds.loaded == 41  # each scan read once, in a stream
    assert len(subs) == 3
    for s in subs:
        assert s.points.shape == (4096, 3) and s.points.dtype == np.float32
        np.testing.assert_allclose(s.points.mean(axis=0), 0.0, atol=0.02)
        assert np.linalg.norm(s.points, axis=1).mean() == pytest.approx(0.5, abs=0.01)
        assert np.abs(s.points).max() <= 1.0
        assert s.frames[1] - s.frames[0] == 20
    again = list(pointnetvlad_submaps(_Drive(), length=20.0, stride=10.0, seed=0))
    np.testing.assert_array_equal(subs[1].points, again[1].points)


def test_submaps_of_real_kitti() -> None:
    path = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "kitti_scans"
    if not path.is_dir():
        pytest.skip(f"real data not found at {path}")
    from seqlpd.data.kitti import KittiOdometry

    ds = KittiOdometry(path=str(path / "sequences" / "00"), published_tr=True, partial=True)
    subs = list(pointnetvlad_submaps(ds, length=5.0, stride=5.0))
    assert len(subs) == 1 and subs[0].points.shape == (4096, 3)


@pytest.mark.parametrize("order", ["scan", "shuffled"])
def test_voxel_downsample_gives_the_centroids_of_unique_on_every_key_to_the_bit(
        order: str) -> None:
    # a scan-like cloud: points along rays, so consecutive points often share a voxel
    rng = np.random.default_rng(11)
    az = np.repeat(np.linspace(-np.pi, np.pi, 400, endpoint=False), 30)
    r = np.tile(np.linspace(2.0, 60.0, 30), 400) + rng.normal(0, 0.05, az.size)
    pts = np.stack([r * np.cos(az), r * np.sin(az), rng.normal(0, 0.3, az.size)], 1)
    pts = pts.astype(np.float32)
    if order == "shuffled":
        pts = pts[rng.permutation(len(pts))]
    _, inv, counts = np.unique(_voxel_keys(pts, 0.3), return_inverse=True, return_counts=True)
    want = np.stack([np.bincount(inv, weights=pts[:, c]) for c in range(3)], 1) / counts[:, None]
    got = voxel_downsample(pts, 0.3)
    assert got.tobytes() == want.tobytes()
    assert voxel_downsample(pts[:0], 0.3).shape == (0, 3)
