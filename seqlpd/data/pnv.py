"""The PointNetVLAD benchmark format: float64 submaps, run folders and restricted pickles.

A run folder holds ``pointcloud_locations_*.csv`` (timestamp, northing, easting) and a
submap folder named after it (``pointcloud_locations_20m_10overlap.csv`` ->
``pointcloud_20m_10overlap/<timestamp>.bin``), each submap 4096 x 3 float64, normalised
to [-1, 1].
"""

from __future__ import annotations

import csv
import logging
import os
import pickle
from pathlib import Path
from typing import Any, BinaryIO, ClassVar

import numpy as np

from seqlpd.core.component import Params
from seqlpd.core.dataset import Dataset
from seqlpd.data.formats import finalize_points
from seqlpd.data.kitti import check_index
from seqlpd.errors import DataError
from seqlpd.types import Frame

logger = logging.getLogger(__name__)

#: Globals a pickle of built-in data may need (protocols < 4 build sets through these).
_ALLOWED_GLOBALS = {("builtins", n) for n in ("set", "frozenset", "bytearray", "complex")} | {
    ("__builtin__", n) for n in ("set", "frozenset", "bytearray", "complex")}


class _BuiltinsOnly(pickle.Unpickler):
    """Unpickler that builds only built-in containers and scalars, never arbitrary classes."""

    def __init__(self, file: BinaryIO, source: Path) -> None:
        super().__init__(file, encoding="latin1")
        self.source = source

    def find_class(self, module: str, name: str) -> Any:
        if (module, name) in _ALLOWED_GLOBALS:
            return super().find_class(module, name)
        raise DataError(f"{self.source}: refused to unpickle global '{module}.{name}': only "
                        f"built-in types (dict, list, tuple, str, int, float, bool, None, set) "
                        f"are admitted")


def load_pickle(path: str | os.PathLike[str]) -> Any:
    """Load a pickle of built-in types only; any class or function in it is refused."""
    p = Path(path)
    try:
        with p.open("rb") as fh:
            return _BuiltinsOnly(fh, p).load()
    except DataError:
        raise
    except OSError as exc:
        raise DataError(f"{p}: cannot read pickle ({exc.strerror})") from exc
    except (pickle.UnpicklingError, EOFError, ValueError, TypeError, IndexError) as exc:
        raise DataError(f"{p}: not a readable pickle ({type(exc).__name__}: {exc})") from exc


def read_pnv_bin(path: str | os.PathLike[str], n_points: int = 4096) -> np.ndarray:
    """Read one PointNetVLAD submap: ``n_points`` x 3 float64, returned as float32."""
    p = Path(path)
    try:
        size = p.stat().st_size
    except OSError as exc:
        raise DataError(f"{p}: cannot read submap ({exc.strerror})") from exc
    if size != n_points * 24:
        whole = "" if size % 24 else f" ({size // 24} points)"
        raise DataError(f"{p}: a PointNetVLAD submap is {n_points} x 3 float64 = "
                        f"{n_points * 24} bytes; this file has {size}{whole}")
    return finalize_points(np.fromfile(p, dtype="<f8").reshape(n_points, 3), p)


def read_locations(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    """Read ``pointcloud_locations_*.csv``; return timestamps (int) and (N, 2) northing, easting."""
    p = Path(path)
    try:
        with p.open(newline="") as fh:
            rows = list(csv.reader(fh))
    except OSError as exc:
        raise DataError(f"{p}: cannot read ({exc.strerror})") from exc
    if not rows or [c.strip() for c in rows[0][:3]] != ["timestamp", "northing", "easting"]:
        raise DataError(f"{p}: expected a header 'timestamp,northing,easting', got "
                        f"{','.join(rows[0]) if rows else '(empty file)'!r}")
    stamps, pos = [], []
    for lineno, row in enumerate(rows[1:], start=2):
        if not row:
            continue
        try:
            stamps.append(int(row[0]))
            pos.append((float(row[1]), float(row[2])))
        except (ValueError, IndexError) as exc:
            raise DataError(f"{p}: line {lineno}: expected timestamp,northing,easting, got "
                            f"{','.join(row)!r}") from exc
    if not stamps:
        raise DataError(f"{p}: no locations")
    return np.asarray(stamps, dtype=np.int64), np.asarray(pos, dtype=np.float64)


class PointNetVLADRunParams(Params):
    """Parameters of :class:`PointNetVLADRun`."""

    path: str
    locations: str | None = None
    """Which ``pointcloud_locations_*.csv`` to use when the run has several."""
    n_points: int = 4096


class PointNetVLADRun(Dataset[PointNetVLADRunParams]):
    """One run of the PointNetVLAD benchmark (e.g. ``oxford/2014-05-19-13-20-57``)."""

    name: ClassVar[str] = "pnv_run"

    def __init__(self, **params: object) -> None:
        super().__init__(**params)
        p = self.params
        self.root = Path(p.path).expanduser()
        csv_path = self._locations_file(p.locations)
        self.stamps, self.northing_easting = read_locations(csv_path)
        folder = self.root / csv_path.stem.replace("pointcloud_locations", "pointcloud", 1)
        if not folder.is_dir():
            raise DataError(f"{csv_path}: its submap folder {folder} is missing")
        self.files = [folder / f"{s}.bin" for s in self.stamps]
        missing = [f for f in self.files if not f.is_file()]
        if missing:
            raise DataError(f"{csv_path}: {len(missing)} of {len(self.files)} listed submaps are "
                            f"missing, first {missing[0]}")

    def _locations_file(self, name: str | None) -> Path:
        if name:
            return self.root / name
        found = sorted(self.root.glob("pointcloud_locations_*.csv"))
        if len(found) != 1:
            what = "no" if not found else f"{len(found)} ({', '.join(f.name for f in found)})"
            raise DataError(f"{self.root}: {what} pointcloud_locations_*.csv files; a run folder "
                            f"needs one, or pass locations= to choose")
        return found[0]

    def __len__(self) -> int:
        return len(self.files)

    def __getitem__(self, index: int) -> Frame:
        i = check_index(index, len(self))
        pts = read_pnv_bin(self.files[i], self.params.n_points)
        return Frame(index=i, points=pts, timestamp=float(self.stamps[i]) * 1e-6)

    @property
    def positions(self) -> np.ndarray:
        """``(N, 2)`` northing, easting in metres (the submaps carry no orientation)."""
        return self.northing_easting.copy()

    @property
    def timestamps(self) -> np.ndarray:
        """Seconds (the CSV holds microseconds)."""
        return self.stamps.astype(np.float64) * 1e-6
