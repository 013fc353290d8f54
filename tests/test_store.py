"""Saving and loading the online detector: resume equality, corruption, config mismatch."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import numpy as np
import pytest

import seqlpd.online.store as store
from seqlpd.errors import ConfigError, DataError
from seqlpd.online import LoopDetector
from seqlpd.verification.candidates import stride_points
from tests.online_helpers import as_tuples, config, detector, feed, stream

SETTINGS = {"recluster": "sync", "min_cluster_frames": 100, "recluster_every": 150,
            "threshold": -0.3}


def test_save_mid_stream_reload_continue_equals_uninterrupted(tmp_path: Path) -> None:
    _, d = stream()
    whole = detector(clusters=True, **SETTINGS)
    expected = feed(whole, d)

    first = detector(clusters=True, **SETTINGS)
    feed(first, d, stop=130)
    db = tmp_path / "map.sqlite"
    first.save(db)
    feed(first, d, start=130, stop=170)
    first.save(db)  # incremental: only frames 130..169 are written
    del first  # "kill": nothing but the file survives
    resumed = LoopDetector.load(db)
    assert len(resumed) == 170 and resumed.stats.frames == 170
    feed(resumed, d, start=170)
    assert as_tuples(resumed.closures) == as_tuples(expected)
    assert resumed.clusters is not None and whole.clusters is not None
    np.testing.assert_array_equal(resumed.clusters.state.labels,  # type: ignore[union-attr]
                                  whole.clusters.state.labels)  # type: ignore[union-attr]
    np.testing.assert_array_equal(resumed.map.descriptors, whole.map.descriptors)


def test_poses_timestamps_and_points_survive(tmp_path: Path) -> None:
    det = detector()
    rng = np.random.default_rng(0)
    pose = np.eye(4)
    pose[:3, 3] = [1.0, 2.0, 3.0]
    pts = (rng.normal(size=(300, 3)) * 10).astype(np.float32)
    det.add(pts, timestamp=5.0, pose=pose)
    det.save(tmp_path / "m.db")
    back = LoopDetector.load(tmp_path / "m.db")
    np.testing.assert_array_equal(back.map.poses[0], pose)
    kept = stride_points(pts, det.params.keep_points, det.params.keep_voxel)
    np.testing.assert_array_equal(det.map.points[0], kept)
    np.testing.assert_array_equal(back.map.points[0], kept)
    assert back.map.timestamps[0] == 5.0 and back._last_ts == 5.0


def test_truncated_file_gives_clear_error(tmp_path: Path) -> None:
    _, d = stream(n_lap=60)
    det = detector()
    feed(det, d)
    db = tmp_path / "map.db"
    det.save(db)
    data = db.read_bytes()
    db.write_bytes(data[: len(data) // 2])
    with pytest.raises(DataError, match=r"map\.db.*(truncated|corrupt)"):
        LoopDetector.load(db)


def test_flipped_byte_fails_checksum(tmp_path: Path) -> None:
    _, d = stream(n_lap=40)
    det = detector()
    feed(det, d)
    db = tmp_path / "map.db"
    det.save(db)
    with sqlite3.connect(db) as con:  # corrupt one descriptor without breaking SQLite itself
        blob = bytearray(con.execute("SELECT descriptor FROM entries WHERE idx=7").fetchone()[0])
        blob[5] ^= 0xFF
        con.execute("UPDATE entries SET descriptor=? WHERE idx=7", (bytes(blob),))
    with pytest.raises(DataError, match="checksum mismatch in entry 7"):
        LoopDetector.load(db)


def test_failed_save_leaves_previous_save_usable(tmp_path: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    _, d = stream(n_lap=60)
    det = detector()
    feed(det, d, stop=100)
    db = tmp_path / "map.db"
    det.save(db)
    feed(det, d, start=100)
    calls = {"n": 0}
    real = store._crc

    def failing(*parts: bytes | None) -> int:
        calls["n"] += 1
        if calls["n"] > len(d) - 100 + 2:  # after the new entries are inserted
            raise OSError("disk full (simulated)")
        return real(*parts)

    monkeypatch.setattr(store, "_crc", failing)
    with pytest.raises(OSError, match="disk full"):
        det.save(db)
    monkeypatch.setattr(store, "_crc", real)
    back = LoopDetector.load(db)
    assert len(back) == 100
    np.testing.assert_array_equal(back.map.descriptors, d[:100])


def test_loading_with_another_config_names_the_difference(tmp_path: Path) -> None:
    _, d = stream(n_lap=40)
    det = LoopDetector.from_config(config())
    feed(det, d)
    db = tmp_path / "map.db"
    det.save(db)
    LoopDetector.load(db, config=config())  # same config: fine
    other = config()
    other["matcher"]["params"] = {**other["matcher"]["params"], "ds": 8}
    with pytest.raises(ConfigError, match=r"matcher\.params\.ds: 5 -> 8"):
        LoopDetector.load(db, config=other)


def test_components_detector_checked_against_config(tmp_path: Path) -> None:
    _, d = stream(n_lap=40)
    det = detector()
    feed(det, d)
    det.save(tmp_path / "map.db")
    other = config()
    other["descriptor"]["params"] = {**other["descriptor"]["params"], "q": 16, "t": 2}
    with pytest.raises(ConfigError, match=r"descriptor\.params\.q: 8 -> 16"):
        LoopDetector.load(tmp_path / "map.db", config=other)


def test_not_a_database(tmp_path: Path) -> None:
    p = tmp_path / "x.db"
    p.write_bytes(b"this is not sqlite" * 100)
    with pytest.raises(DataError, match="not a SQLite file"):
        LoopDetector.load(p)
    with pytest.raises(DataError, match="no such detector database"):
        LoopDetector.load(tmp_path / "missing.db")
