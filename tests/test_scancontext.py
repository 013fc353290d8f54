"""Tests of Scan Context: exact cells, distance, yaw, registration, conformance."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from seqlpd import ConfigError, InputError
from seqlpd.descriptors.scancontext import ScanContext, ring_keys
from seqlpd.matching.scancontext import ScanContextMatcher, scan_context_distance

# This file lives at <repo>/tests/; the data sits beside <repo>.
DATA = Path(os.environ.get("SEQLPD_SHARED_DATA",
                           Path(__file__).resolve().parents[1].parent / "shared" / "data"))
SCANS = DATA / "kitti_scans" / "sequences"


def kitti_scan(seq: str, i: int) -> np.ndarray:
    path = SCANS / seq / "velodyne" / f"{i:06d}.bin"
    if not path.exists():
        pytest.skip(f"real KITTI scan not found: {path}")
    return np.fromfile(path, dtype=np.float32).reshape(-1, 4)


def rotate(cloud: np.ndarray, degrees: float) -> np.ndarray:
    a = np.deg2rad(degrees)
    out = cloud.copy()
    c, s = np.cos(a), np.sin(a)
    out[:, 0] = c * cloud[:, 0] - s * cloud[:, 1]
    out[:, 1] = s * cloud[:, 0] + c * cloud[:, 1]
    return out


def slow_scan_context(cloud: np.ndarray, rings: int = 20, sectors: int = 60,
                      max_range: float = 80.0, h: float = 2.0) -> np.ndarray:
    """Independent per-point loop, written from the paper's description."""
    out = np.full((rings, sectors), -np.inf)
    for x, y, z in cloud[:, :3].astype(np.float64):
        r = (x * x + y * y) ** 0.5
        if r >= max_range:
            continue
        theta = np.degrees(np.arctan2(y, x)) % 360.0
        i = min(int(r / (max_range / rings)), rings - 1)
        j = min(int(theta / (360.0 / sectors)), sectors - 1)
        out[i, j] = max(out[i, j], z + h)
    out[np.isinf(out)] = 0.0
    return out


def slow_distance(a: np.ndarray, b: np.ndarray) -> tuple[float, int]:
    """Roll b one column at a time and average cosine over columns non-empty in both."""
    best, best_shift = -np.inf, 0
    for s in range(a.shape[1]):
        rb = np.roll(b, s, axis=1)
        sims = [a[:, j] @ rb[:, j] / (np.linalg.norm(a[:, j]) * np.linalg.norm(rb[:, j]))
                for j in range(a.shape[1]) if a[:, j].any() and rb[:, j].any()]
        sim = float(np.mean(sims)) if sims else 0.0
        if sim > best:
            best, best_shift = sim, s
    return 1.0 - best, best_shift


def test_defaults_are_the_papers() -> None:
    d, m = ScanContext(), ScanContextMatcher()
    assert (d.params.num_rings, d.params.num_sectors, d.params.max_range) == (20, 60, 80.0)
    assert d.params.sensor_height == 2.0 and d.dim == 1200
    assert m.params.exclude_recent == 50 and m.params.num_candidates == 10


def test_cells_hold_max_height_and_empty_cells_are_zero() -> None:
    pts = np.array([[5.0, 0.1, 1.0], [5.5, 0.2, -0.5],  # ring 1, sector 0: max(3.0, 1.5)
                    [0.0, 10.0, -1.0],                    # ring 2, sector 15 (90 deg)
                    [-30.0, -0.01, 0.0],                  # ring 7, sector 30 (just past 180)
                    [100.0, 0.0, 5.0]], dtype=np.float32)  # beyond 80 m: not described
    grid = ScanContext().describe([pts])[0].reshape(20, 60)
    assert grid[1, 0] == pytest.approx(3.0)
    assert grid[2, 15] == pytest.approx(1.0)
    assert grid[7, 30] == pytest.approx(2.0)
    assert np.count_nonzero(grid) == 3


def test_matches_slow_reference_on_real_scan() -> None:
    cloud = kitti_scan("00", 0)[::25]
    fast = ScanContext().describe([cloud])[0].reshape(20, 60)
    np.testing.assert_allclose(fast, slow_scan_context(cloud), rtol=1e-6, atol=1e-5)
    keys = ring_keys(fast.reshape(1, -1), 20)[0]
    np.testing.assert_allclose(keys, fast.mean(axis=1), rtol=1e-6)


def test_distance_matches_slow_reference() -> None:
    rng = np.random.default_rng(0)
    for _ in range(3):
        a, b = rng.random((20, 60)), rng.random((20, 60))
        a[:, rng.integers(0, 60, 15)] = 0.0  # some empty sectors
        b[:, rng.integers(0, 60, 15)] = 0.0
        want, shift = slow_distance(a, b)
        got, yaw = scan_context_distance(a.ravel(), b.ravel())
        assert got == pytest.approx(want, abs=1e-5)
        assert yaw == pytest.approx(180.0 - (180.0 - shift * 6.0) % 360.0)


@pytest.mark.parametrize("yaw", [37.0, 123.0, -75.0, 180.0, -8.0])
def test_yaw_estimate_recovers_rotation_of_real_scan(yaw: float) -> None:
    cloud = kitti_scan("00", 3)
    sc = ScanContext()
    base, turned = sc.describe([cloud, rotate(cloud, yaw)])
    dist, est = scan_context_distance(turned, base)
    err = (est - yaw + 180.0) % 360.0 - 180.0
    assert abs(err) <= 6.0, f"rotated by {yaw} deg, estimated {est} deg"
    assert dist < 0.15


def test_matcher_finds_rotated_revisit_among_real_scans() -> None:
    clouds = [kitti_scan("00", i) for i in range(10)] + [kitti_scan("05", i) for i in range(10)]
    sc = ScanContext()
    db = sc.describe(clouds)
    m = ScanContextMatcher(exclude_recent=0, num_candidates=5)
    m.fit(db)
    query = sc.describe([rotate(kitti_scan("05", 4), 160.0)])
    res = m.match(query, k=3)
    assert res.best is not None and res.best.index == 14 and res.best.reverse
    assert [c.distance for c in res.candidates] == sorted(c.distance for c in res.candidates)
    assert 0.0 <= res.score <= 1.0


def test_recent_frames_are_excluded() -> None:
    db = np.abs(np.random.default_rng(1).normal(size=(80, 1200))).astype(np.float32)
    m = ScanContextMatcher(exclude_recent=50)
    m.fit(db)
    res = m.match(db[70:71], query_index=70, k=10)
    assert res.candidates and all(c.index <= 20 for c in res.candidates)
    # only the past counts: frame 10 has no frame 50 or more before it, later ones are future
    res = m.match(db[10:11], query_index=10)
    assert not res.candidates and res.score == float("-inf")


def test_bad_input_is_rejected_with_the_expected_shape() -> None:
    m = ScanContextMatcher()
    with pytest.raises(InputError, match=r"dimension 192, this matcher needs 1200"):
        m.fit(np.zeros((5, 192), dtype=np.float32))
    with pytest.raises(ConfigError, match="num_rings"):
        ScanContext(num_rings=0)
    with pytest.raises(InputError, match="NaN"):
        ScanContext().describe([np.full((10, 3), np.nan, dtype=np.float32)])


def test_registered_as_a_built_in() -> None:
    from seqlpd import get_registry

    reg = get_registry(reload=True)
    for kind, cls in (("descriptor", ScanContext), ("matcher", ScanContextMatcher)):
        spec = reg.get(kind, "scancontext")
        assert spec.cls is cls and spec.distribution == "seqlpd"


@pytest.mark.parametrize("cls", [ScanContext, ScanContextMatcher])
def test_passes_the_conformance_kit(cls: type) -> None:
    from seqlpd.testing import assert_conforms

    results = assert_conforms(cls)
    assert {r.status for r in results} <= {"pass", "info", "skip"}


CONFIG = Path(__file__).resolve().parents[1] / "configs" / "demo.yaml"


def test_the_default_pipeline_runs_scan_context() -> None:
    from seqlpd import load_config

    cfg, resolved = load_config(CONFIG)
    assert resolved["descriptor"]["type"] == "scancontext"
    assert resolved["matcher"]["type"] == "seqslam"
    assert resolved["search"]["mode"] == "nearest"
    assert cfg is not None


def test_seqslam_ranks_by_the_column_shift_distance() -> None:
    """The descriptor's own distance reaches the sequence matcher through the assembly."""
    from seqlpd import LoopDetector, build

    desc = ScanContext()
    a = LoopDetector(desc, build("matcher", "seqslam", ds=3, exclude_recent=5))
    assert desc.has_own_distance and a.matcher.distance_fn is not None
    rng = np.random.default_rng(0)
    db = rng.random((30, desc.dim)).astype(np.float32)
    turned = np.roll(db.reshape(-1, 20, 60), 17, axis=2).reshape(30, -1)  # same places, turned
    d = desc.distance(db[:4], turned[:2])
    assert d.shape == (4, 2) and d[0, 0] < 1e-5 and d[1, 1] < 1e-5 and d[2, 0] > 0.05
    a.matcher.fit(np.vstack([db, turned[10:13]]))
    res = a.matcher.match(turned[10:13], query_index=32, k=1)
    assert res.best is not None and res.best.index == 12
