"""A map file is checked whole: every stored field is under a checksum, a load reads one
consistent snapshot while another process saves, and foreign SQLite files are refused."""

from __future__ import annotations

import sqlite3
import threading
from pathlib import Path

import numpy as np
import pytest

from seqlpd.errors import DataError
from seqlpd.online import LoopDetector
from tests.online_helpers import detector, feed, stream


@pytest.fixture()
def saved(tmp_path: Path) -> Path:
    _, desc = stream(n_lap=40)
    det = detector(clusters=True, min_cluster_frames=40, recluster_every=40, recluster="sync")
    rng = np.random.default_rng(0)
    pose = np.eye(4)
    for i, d in enumerate(desc):
        pose = pose.copy()
        pose[0, 3] = float(i)
        det.add_descriptor(d, timestamp=0.1 * i, pose=pose,
                           points=rng.normal(size=(50, 3)).astype(np.float32))
    path = tmp_path / "map.sqlite"
    det.save(path)
    return path


@pytest.mark.parametrize("sql", [
    "UPDATE entries SET frame_id = frame_id + 1 WHERE idx = 3",
    "UPDATE entries SET timestamp = timestamp + 1 WHERE idx = 5",
    "UPDATE entries SET points_shape = '[25, 6]' WHERE idx = 7",
    "UPDATE arrays SET shape = '[1, -1]' WHERE name = 'labels'",
    "UPDATE arrays SET name = 'keys2' WHERE name = 'keys'",
    "UPDATE arrays SET dtype = '<i4' WHERE name = 'labels'",
    "UPDATE meta SET value = replace(value, '\"ds\": 5', '\"ds\": 11') WHERE key = 'components'",
    "UPDATE meta SET value = '{' WHERE key = 'online'",
    "DELETE FROM meta WHERE key = 'stats'",
])
def test_any_changed_field_is_a_data_error(saved: Path, sql: str) -> None:
    with sqlite3.connect(saved) as con:
        cur = con.execute(sql)
        assert cur.rowcount == 1, f"the test's change did not apply: {sql}"
    with pytest.raises(DataError, match=r"corrupt|malformed"):
        LoopDetector.load(saved)


def test_random_byte_flips_never_load_silently_different(saved: Path) -> None:
    good = LoopDetector.load(saved)
    data = saved.read_bytes()
    rng = np.random.default_rng(1)
    silent = 0
    for _ in range(60):
        flipped = bytearray(data)
        pos = int(rng.integers(100, len(data)))
        flipped[pos] ^= 1 << int(rng.integers(0, 8))
        bad = saved.with_name("flipped.sqlite")
        bad.write_bytes(bytes(flipped))
        try:
            back = LoopDetector.load(bad)
        except DataError:
            continue
        same = (np.array_equal(back.map.descriptors, good.map.descriptors)
                and back.params == good.params and back.stats == good.stats
                and [c.match for c in back.closures] == [c.match for c in good.closures])
        silent += not same
    assert silent == 0


def test_foreign_sqlite_file_is_refused(tmp_path: Path) -> None:
    other = tmp_path / "app.sqlite"
    with sqlite3.connect(other) as con:
        con.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
        con.execute("INSERT INTO meta VALUES ('owner', 'another app')")
    before = other.read_bytes()
    det = detector()
    feed(det, stream(n_lap=10)[1])
    with pytest.raises(DataError, match=r"not a seqlpd map|does not mark it"):
        det.save(other)
    with pytest.raises(DataError, match=r"not a seqlpd map|does not mark it"):
        LoopDetector.load(other)
    with sqlite3.connect(other) as con:
        assert con.execute("SELECT COUNT(*) FROM meta").fetchone()[0] == 1
    assert other.read_bytes() == before


def test_loads_during_saves_see_one_consistent_map(tmp_path: Path) -> None:
    _, desc = stream(n_lap=40)
    det = detector()
    path = tmp_path / "live.sqlite"
    feed(det, desc, stop=20)
    det.save(path)
    done = threading.Event()

    def writer() -> None:
        for i in range(20, len(desc)):
            det.add_descriptor(desc[i], timestamp=0.1 * i)
            det.save(path)
        done.set()

    t = threading.Thread(target=writer)
    t.start()
    loads = 0
    while not done.is_set():
        back = LoopDetector.load(path)
        n = len(back)
        assert back.stats.inserted == n and len(back.map.frames) == n
        assert all(c.query < n for c in back.closures)
        loads += 1
    t.join()
    assert loads > 0


def test_load_is_read_only(saved: Path, tmp_path: Path,
                           monkeypatch: pytest.MonkeyPatch) -> None:
    """load opens the map read-only (checked on the connection it asks SQLite for, since a
    root test run may write to read-only folders anyway) and writes nothing beside it."""
    import stat

    import seqlpd.online.store as store

    opened: list[tuple[str, bool]] = []
    real = store.sqlite3.connect

    def spy(target: str, *args: object, **kwargs: object) -> sqlite3.Connection:
        opened.append((str(target), bool(kwargs.get("uri"))))
        return real(target, *args, **kwargs)  # type: ignore[arg-type]

    folder = tmp_path / "ro"
    folder.mkdir()
    copy = folder / "map.sqlite"
    copy.write_bytes(saved.read_bytes())
    copy.chmod(stat.S_IRUSR)
    folder.chmod(stat.S_IRUSR | stat.S_IXUSR)
    monkeypatch.setattr(store.sqlite3, "connect", spy)
    try:
        back = LoopDetector.load(copy)
        assert len(back) > 0
    finally:
        folder.chmod(stat.S_IRWXU)
    assert opened and all(uri and target.endswith("?mode=ro") for target, uri in opened)
    assert sorted(p.name for p in folder.iterdir()) == ["map.sqlite"]


def test_loading_leaves_no_files_beside_the_map(saved: Path) -> None:
    before = sorted(p.name for p in saved.parent.iterdir())
    LoopDetector.load(saved)
    assert sorted(p.name for p in saved.parent.iterdir()) == before
