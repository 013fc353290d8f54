"""Saving and loading an online detector's map in one SQLite file (WAL mode).

Why SQLite: it is in the standard library, every save is one transaction (a crash or a failed
save leaves the last committed save intact), and rows already written are never rewritten, so
saving a long drive costs only its new frames. After each save the WAL is checkpointed into
the main file, which is then complete on its own and can be copied.

Every array is stored as raw little-endian bytes with its dtype and shape, plus a CRC32 of the
bytes; loading checks each checksum and SQLite's own ``quick_check``. Nothing is unpickled.
"""

from __future__ import annotations

import json
import sqlite3
import zlib
from collections.abc import Iterator
from contextlib import closing, contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from seqlpd.errors import DataError

FORMAT_VERSION = 2
_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS entries (
    idx INTEGER PRIMARY KEY, frame_id INTEGER NOT NULL, timestamp REAL,
    descriptor BLOB NOT NULL, pose BLOB, points BLOB, points_shape TEXT, crc INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS arrays (
    name TEXT PRIMARY KEY, dtype TEXT NOT NULL, shape TEXT NOT NULL, data BLOB NOT NULL,
    crc INTEGER NOT NULL);
"""


def _crc(*parts: bytes | None) -> int:
    c = 0
    for p in parts:
        c = zlib.crc32(p or b"", c)
    return c


@contextmanager
def _connect(path: Path) -> Iterator[sqlite3.Connection]:
    with closing(sqlite3.connect(str(path), isolation_level=None)) as con:
        yield con


def save_state(path: str | Path, state: dict[str, Any]) -> None:
    """Write ``state`` (see :meth:`LoopDetector.save`) incrementally, in one transaction.

    ``state["entries"]`` is a list of per-entry rows ``(idx, frame_id, timestamp,
    descriptor, pose, points)``; rows whose ``idx`` the file already holds are skipped.
    ``state["arrays"]`` maps names to arrays rewritten on every save; ``state["meta"]`` maps
    names to JSON-able values.
    """
    path = Path(path)
    try:
        with _connect(path) as con:
            con.execute("PRAGMA journal_mode=WAL")
            con.execute("PRAGMA synchronous=FULL")
            con.executescript(_SCHEMA)
            con.execute("BEGIN IMMEDIATE")
            try:
                (have,) = con.execute("SELECT COUNT(*) FROM entries").fetchone()
                row = con.execute("SELECT value FROM meta WHERE key='map_id'").fetchone()
                if (row is not None and json.loads(row[0]) != state["meta"]["map_id"]) or \
                        have > len(state["entries"]):
                    # another map (or an older state of this one) is in the file: replace it
                    con.execute("DELETE FROM entries")
                    con.execute("DELETE FROM meta")
                    have = 0
                rows = []
                for idx, frame_id, ts, desc, pose, pts in state["entries"]:
                    if idx < have:
                        continue
                    d = np.ascontiguousarray(desc, "<f4").tobytes()
                    pb = None if pose is None else np.ascontiguousarray(pose, "<f8").tobytes()
                    xb = None if pts is None else np.ascontiguousarray(pts, "<f4").tobytes()
                    shape = None if pts is None else json.dumps(list(np.shape(pts)))
                    rows.append((idx, frame_id, ts, d, pb, xb, shape, _crc(d, pb, xb)))
                con.executemany("INSERT INTO entries VALUES (?,?,?,?,?,?,?,?)", rows)
                con.execute("DELETE FROM arrays")
                for name, arr in state["arrays"].items():
                    a = np.ascontiguousarray(arr)
                    a = a.astype(a.dtype.newbyteorder("<"), copy=False)
                    b = a.tobytes()
                    con.execute("INSERT INTO arrays VALUES (?,?,?,?,?)",
                                (name, a.dtype.str, json.dumps(list(a.shape)), b, _crc(b)))
                meta = {**state["meta"], "format_version": FORMAT_VERSION}
                con.executemany("INSERT OR REPLACE INTO meta VALUES (?, ?)",
                                [(k, json.dumps(v, sort_keys=True)) for k, v in meta.items()])
                con.execute("COMMIT")
            except BaseException:
                con.execute("ROLLBACK")
                raise
            con.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    except sqlite3.Error as exc:
        raise DataError(f"{path}: could not save the detector database: {exc}") from exc


def load_state(path: str | Path) -> dict[str, Any]:
    """Read and verify a database written by :func:`save_state`."""
    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path}: no such detector database")
    try:
        with _connect(path) as con:
            check = con.execute("PRAGMA quick_check").fetchone()[0]
            if check != "ok":
                raise DataError(f"{path}: the detector database is corrupt ({check}); restore "
                                f"a backup or rebuild the map")
            meta = {k: json.loads(v) for k, v in con.execute("SELECT key, value FROM meta")}
            version = meta.get("format_version")
            if version != FORMAT_VERSION:
                raise DataError(f"{path}: detector database format version {version!r}; this "
                                f"seqlpd reads version {FORMAT_VERSION}")
            arrays = {}
            for name, dtype, shape, data, crc in con.execute("SELECT * FROM arrays"):
                if _crc(data) != crc:
                    raise DataError(f"{path}: checksum mismatch in array '{name}': the file is "
                                    f"corrupt")
                arrays[name] = np.frombuffer(data, dtype=np.dtype(dtype)).reshape(
                    json.loads(shape)).copy()
            entries = [_entry(path, row) for row in
                       con.execute("SELECT * FROM entries ORDER BY idx")]
    except sqlite3.DatabaseError as exc:
        raise DataError(f"{path}: not a readable detector database ({exc}); the file may be "
                        f"truncated or corrupt") from exc
    for i, e in enumerate(entries):
        if e[0] != i:
            raise DataError(f"{path}: entry {i} is missing (found {e[0]}): the file is corrupt")
    return {"meta": meta, "arrays": arrays, "entries": entries}


def _entry(path: Path, row: tuple[Any, ...]) -> tuple[Any, ...]:
    idx, frame_id, ts, d, pb, xb, shape, crc = row
    if _crc(d, pb, xb) != crc:
        raise DataError(f"{path}: checksum mismatch in entry {idx}: the file is corrupt")
    desc = np.frombuffer(d, "<f4").astype(np.float32)
    pose = None if pb is None else np.frombuffer(pb, "<f8").reshape(4, 4).copy()
    pts = None if xb is None else np.frombuffer(xb, "<f4").reshape(json.loads(shape)).copy()
    return idx, frame_id, ts, desc, pose, pts


def config_differences(saved: Any, given: Any, prefix: str = "") -> list[str]:
    """Key paths where two resolved configs differ, as ``key: saved -> given`` lines."""
    if isinstance(saved, dict) and isinstance(given, dict):
        out = []
        for k in sorted(set(saved) | set(given)):
            key = f"{prefix}.{k}" if prefix else str(k)
            if k not in saved:
                out.append(f"{key}: (absent) -> {given[k]!r}")
            elif k not in given:
                out.append(f"{key}: {saved[k]!r} -> (absent)")
            else:
                out += config_differences(saved[k], given[k], key)
        return out
    return [] if saved == given else [f"{prefix or '(root)'}: {saved!r} -> {given!r}"]
