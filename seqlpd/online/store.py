"""Saving and loading an online detector's map in one SQLite file (rollback journal).

Why SQLite: it is in the standard library, every save is one transaction (a crash or a failed
save leaves the last committed save intact), and rows already written are never rewritten, so
saving a long drive costs only its new frames. The rollback journal (not WAL) keeps the map one
self-contained file after every save, and lets ``load`` open it read-only, from a read-only
folder too, without leaving ``-wal`` / ``-shm`` files beside it.

Every stored field is under a CRC32: an entry's checksum covers its index, frame id,
timestamp, descriptor, pose, points and their shape; an array's covers its name, dtype, shape
and bytes; one checksum covers the whole meta table. Arrays are raw little-endian bytes.
Loading reads everything inside one read transaction (a save running at the same time is
either wholly seen or not at all), runs SQLite's ``quick_check`` and verifies every checksum.
A file that is not a seqlpd map is refused by both ``load`` and ``save``. Nothing is unpickled.
"""

from __future__ import annotations

import json
import os
import sqlite3
import uuid
import zlib
from collections.abc import Iterator
from contextlib import closing, contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from seqlpd.errors import DataError

FORMAT_VERSION = 2
#: The meta row that marks a file as a seqlpd map (checked before reading or writing).
KIND = "seqlpd.LoopDetector map"
_META_CRC = "meta_crc"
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


def _entry_crc(idx: int, frame_id: int, ts: float | None, d: bytes, pb: bytes | None,
               xb: bytes | None, shape: str | None) -> int:
    head = json.dumps([idx, frame_id, ts, shape]).encode()
    return _crc(head, d, b"P" if pb is not None else b"-", pb,
                b"X" if xb is not None else b"-", xb)


def _array_crc(name: str, dtype: str, shape: str, data: bytes) -> int:
    return _crc(json.dumps([name, dtype, shape]).encode(), data)


def _meta_crc(rows: dict[str, str]) -> int:
    return _crc(json.dumps(sorted((k, v) for k, v in rows.items() if k != _META_CRC)).encode())


@contextmanager
def _connect(path: Path, *, read_only: bool = False) -> Iterator[sqlite3.Connection]:
    target = f"{path.resolve().as_uri()}?mode=ro" if read_only else str(path)
    with closing(sqlite3.connect(target, isolation_level=None, timeout=30.0,
                                 uri=read_only)) as con:
        yield con


def _check_header(path: Path) -> None:
    """Refuse, before SQLite opens it, a file that is not a rollback-journal SQLite database:
    seqlpd maps never use WAL, and opening another application's WAL database would leave
    ``-wal`` / ``-shm`` files beside it."""
    with open(path, "rb") as f:
        head = f.read(20)
    if not head:
        raise DataError(f"{path}: an empty file, not a seqlpd map")
    if len(head) < 20 or head[:16] != b"SQLite format 3\x00":
        raise DataError(f"{path}: not a SQLite file, so not a seqlpd map (it may be truncated)")
    if head[18] == 2 or head[19] == 2:
        raise DataError(f"{path}: a SQLite database in WAL mode, which seqlpd maps never "
                        f"use: another application's file; choose another file name")


def _check_is_map(con: sqlite3.Connection, path: Path) -> None:
    """Refuse a SQLite file made by another application (tables of its own, or a meta table
    without seqlpd's marker)."""
    tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type='table'")}
    if not tables:
        return
    if not {"meta", "entries", "arrays"} <= tables:
        raise DataError(f"{path}: a SQLite file with other tables ({', '.join(sorted(tables))})"
                        f", not a seqlpd map; choose another file name")
    row = con.execute("SELECT value FROM meta WHERE key='kind'").fetchone()
    if row is None or row[0] != json.dumps(KIND):
        raise DataError(f"{path}: its meta table does not mark it as a seqlpd map; choose "
                        f"another file name")


def save_state(path: str | Path, state: dict[str, Any]) -> None:
    """Write ``state`` (see :meth:`LoopDetector.save`) incrementally, in one transaction.

    ``state["entries"]`` is a list of per-entry rows ``(idx, frame_id, timestamp,
    descriptor, pose, points)``; rows whose ``idx`` the file already holds are skipped.
    ``state["arrays"]`` maps names to arrays rewritten on every save; ``state["meta"]`` maps
    names to JSON-able values.
    """
    path = Path(path)
    if path.exists():
        if path.is_file() and path.stat().st_size:
            _check_header(path)
        _write(path, path, state)
        return
    # The first save is written beside the map and renamed onto it once committed, so the
    # file appears whole: a load never sees it half made, and a crash leaves no stub that
    # later saves would refuse as another application's file.
    part = path.with_name(f".{path.name}.{uuid.uuid4().hex[:12]}.partial")
    try:
        _write(part, path, state)
        os.replace(part, path)
    finally:
        for leftover in (part, part.with_name(part.name + "-journal")):
            leftover.unlink(missing_ok=True)


def _write(target: Path, path: Path, state: dict[str, Any]) -> None:
    """:func:`save_state` into the file ``target``; errors name ``path``."""
    try:
        with _connect(target) as con:
            _check_is_map(con, path)
            con.execute("PRAGMA journal_mode=DELETE")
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
                    rows.append((idx, frame_id, ts, d, pb, xb, shape,
                                 _entry_crc(idx, frame_id, ts, d, pb, xb, shape)))
                con.executemany("INSERT INTO entries VALUES (?,?,?,?,?,?,?,?)", rows)
                con.execute("DELETE FROM arrays")
                for name, arr in state["arrays"].items():
                    a = np.ascontiguousarray(arr)
                    a = a.astype(a.dtype.newbyteorder("<"), copy=False)
                    b = a.tobytes()
                    shape_s = json.dumps(list(a.shape))
                    con.execute("INSERT INTO arrays VALUES (?,?,?,?,?)",
                                (name, a.dtype.str, shape_s, b,
                                 _array_crc(name, a.dtype.str, shape_s, b)))
                meta = {**state["meta"], "format_version": FORMAT_VERSION, "kind": KIND}
                con.execute("DELETE FROM meta")
                rows_m = {k: json.dumps(v, sort_keys=True) for k, v in meta.items()}
                rows_m[_META_CRC] = json.dumps(_meta_crc(rows_m))
                con.executemany("INSERT INTO meta VALUES (?, ?)", list(rows_m.items()))
                con.execute("COMMIT")
            except BaseException:
                con.execute("ROLLBACK")
                raise
    except sqlite3.Error as exc:
        raise DataError(f"{path}: could not save the detector database: {exc}") from exc


def load_state(path: str | Path) -> dict[str, Any]:
    """Read and verify a database written by :func:`save_state`."""
    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path}: no such detector database")
    _check_header(path)
    try:
        with _connect(path, read_only=True) as con:
            con.execute("BEGIN")  # one read transaction: a concurrent save is seen whole or not
            try:
                _check_is_map(con, path)
                check = con.execute("PRAGMA quick_check").fetchone()[0]
                if check != "ok":
                    raise DataError(f"{path}: the detector database is corrupt ({check}); "
                                    f"restore a backup or rebuild the map")
                raw = dict(con.execute("SELECT key, value FROM meta").fetchall())
                arrays_raw = con.execute("SELECT * FROM arrays").fetchall()
                entries_raw = con.execute("SELECT * FROM entries ORDER BY idx").fetchall()
            finally:
                con.execute("COMMIT")
    except sqlite3.DatabaseError as exc:
        raise DataError(f"{path}: not a readable detector database ({exc}); the file may be "
                        f"truncated or corrupt") from exc
    meta = _meta(path, raw)
    version = meta.get("format_version")
    if version != FORMAT_VERSION:
        raise DataError(f"{path}: detector database format version {version!r}; this "
                        f"seqlpd reads version {FORMAT_VERSION}")
    arrays = dict(_array(path, row) for row in arrays_raw)
    entries = [_entry(path, row) for row in entries_raw]
    for i, e in enumerate(entries):
        if e[0] != i:
            raise DataError(f"{path}: entry {i} is missing (found {e[0]}): the file is corrupt")
    return {"meta": meta, "arrays": arrays, "entries": entries}


def _meta(path: Path, raw: dict[str, str]) -> dict[str, Any]:
    try:
        ok = json.loads(raw.get(_META_CRC, "null")) == _meta_crc(raw)
        meta = {k: json.loads(v) for k, v in raw.items() if k != _META_CRC}
    except (ValueError, TypeError) as exc:
        raise DataError(f"{path}: the meta table is unreadable ({exc}): the file is "
                        f"corrupt") from exc
    if not ok:
        raise DataError(f"{path}: checksum mismatch in the meta table (settings, components, "
                        f"counters): the file is corrupt")
    return meta


def _array(path: Path, row: tuple[Any, ...]) -> tuple[str, np.ndarray]:
    name, dtype, shape, data, crc = row
    if not isinstance(data, bytes) or _array_crc(str(name), str(dtype), str(shape), data) != crc:
        raise DataError(f"{path}: checksum mismatch in array '{name}': the file is corrupt")
    try:
        return str(name), np.frombuffer(data, dtype=np.dtype(dtype)).reshape(
            json.loads(shape)).copy()
    except (TypeError, ValueError) as exc:
        raise DataError(f"{path}: array '{name}' is malformed ({exc}): the file is "
                        f"corrupt") from exc


def _entry(path: Path, row: tuple[Any, ...]) -> tuple[Any, ...]:
    idx, frame_id, ts, d, pb, xb, shape, crc = row
    if not isinstance(d, bytes) or _entry_crc(idx, frame_id, ts, d, pb, xb, shape) != crc:
        raise DataError(f"{path}: checksum mismatch in entry {idx}: the file is corrupt")
    try:
        desc = np.frombuffer(d, "<f4").astype(np.float32)
        pose = None if pb is None else np.frombuffer(pb, "<f8").reshape(4, 4).copy()
        pts = None if xb is None else np.frombuffer(xb, "<f4").reshape(json.loads(shape)).copy()
    except (TypeError, ValueError) as exc:
        raise DataError(f"{path}: entry {idx} is malformed ({exc}): the file is "
                        f"corrupt") from exc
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
