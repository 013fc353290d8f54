"""A folder of scan files (``.bin``, ``.pcd``, ``.ply``, ``.npy``), with optional poses."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import ClassVar

import numpy as np

from seqlpd.core.component import Params
from seqlpd.core.dataset import Dataset
from seqlpd.data.formats import SCAN_EXTENSIONS, read_points
from seqlpd.data.kitti import check_index
from seqlpd.data.poses import check_count, read_kitti_poses, read_times
from seqlpd.errors import DataError
from seqlpd.types import Frame

logger = logging.getLogger(__name__)


def scan_files(folder: Path, extension: str | None = None) -> list[Path]:
    """Sorted scan files of one format in ``folder``; mixing formats is an error."""
    if not folder.is_dir():
        raise DataError(f"{folder}: not a folder")
    exts = (extension.lower() if extension.startswith(".") else f".{extension.lower()}",) \
        if extension else SCAN_EXTENSIONS
    found = {e: sorted(f for f in folder.iterdir() if f.suffix.lower() == e and f.is_file())
             for e in exts}
    found = {e: fs for e, fs in found.items() if fs}
    if not found:
        raise DataError(f"{folder}: no scan files ({', '.join(exts)})")
    if len(found) > 1:
        counts = ", ".join(f"{len(v)} {k}" for k, v in found.items())
        raise DataError(f"{folder}: scans of several formats ({counts}); pass extension= to "
                        f"choose one")
    return next(iter(found.values()))


class ScanFolderParams(Params):
    """Parameters of :class:`ScanFolder`."""

    path: str
    extension: str | None = None
    """Only read files with this extension (e.g. ``pcd``); default: the only one present."""
    poses: str | None = None
    times: str | None = None


class ScanFolder(Dataset[ScanFolderParams]):
    """Scans in one folder, sorted by name, each read by its extension.

    ``poses`` is a file of one LiDAR-frame pose per scan (12 or 16 numbers per line, already
    in the sensor frame: no camera conversion); ``times`` one timestamp per line.
    """

    name: ClassVar[str] = "folder"

    def __init__(self, **params: object) -> None:
        super().__init__(**params)
        p = self.params
        self.root = Path(p.path).expanduser()
        self.files = scan_files(self.root, p.extension)
        self._poses = None
        self._times = None
        if p.poses:
            path = Path(p.poses).expanduser()
            self._poses = read_kitti_poses(path)
            check_count(path, "poses", len(self._poses), len(self.files), self.root)
        if p.times:
            path = Path(p.times).expanduser()
            self._times = read_times(path)
            check_count(path, "timestamps", self._times.size, len(self.files), self.root)

    def __len__(self) -> int:
        return len(self.files)

    def __getitem__(self, index: int) -> Frame:
        i = check_index(index, len(self))
        pose = None if self._poses is None else self._poses[i].copy()
        t = None if self._times is None else float(self._times[i])
        return Frame(index=i, points=read_points(self.files[i]), timestamp=t, pose=pose)

    @property
    def poses(self) -> np.ndarray | None:
        """``(N, 4, 4)`` poses from the poses file, or None."""
        return None if self._poses is None else self._poses.copy()

    @property
    def timestamps(self) -> np.ndarray | None:
        """Seconds from the times file, or None."""
        return None if self._times is None else self._times.copy()
