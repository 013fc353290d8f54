"""KITTI odometry (and SemanticKITTI) sequences: ``velodyne/*.bin``, times, calib and poses."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import ClassVar

import numpy as np

from seqlpd.core.component import Params
from seqlpd.core.dataset import Dataset
from seqlpd.data.formats import read_bin
from seqlpd.data.poses import (
    camera_to_lidar_poses,
    published_tr,
    read_calib_tr,
    read_kitti_poses,
    read_times,
)
from seqlpd.errors import DataError
from seqlpd.types import Frame

logger = logging.getLogger(__name__)


class KittiOdometryParams(Params):
    """Parameters of :class:`KittiOdometry`."""

    path: str
    """The sequence folder (``.../sequences/00``) or the dataset root with ``sequence``."""
    sequence: str | None = None
    poses: str | None = None
    """A KITTI camera poses file; overrides the one found beside the scans."""
    calib: str | None = None
    """A calib.txt to use instead of the one in the folder."""
    published_tr: bool = False
    """Use KITTI's published Tr for this sequence (folder name 00..10) when calib.txt
    has no Tr line, as in copies that kept only P0..P3."""
    partial: bool = False
    """The scans are a subset of the sequence: match each scan to the poses and times line
    given by its file number (``000123.bin`` -> line 124) instead of requiring one line
    per scan."""


class KittiOdometry(Dataset[KittiOdometryParams]):
    """A KITTI odometry sequence folder; camera poses are converted to the LiDAR frame.

    Poses come from the ``poses`` parameter, else ``poses.txt`` in the folder (SemanticKITTI
    and the simulator), else ``../../poses/NN.txt`` (the official layout); without any the
    poses are unknown. ``calib.txt`` is always required.
    """

    name: ClassVar[str] = "kitti"

    def __init__(self, **params: object) -> None:
        super().__init__(**params)
        p = self.params
        root = Path(p.path).expanduser()
        if p.sequence is not None:
            root = root / "sequences" / p.sequence
        self.root = root
        vel = root / "velodyne"
        if not vel.is_dir():
            raise DataError(f"{root}: not a KITTI sequence folder (no velodyne/ folder)")
        self.files = sorted(vel.glob("*.bin"))
        if not self.files:
            raise DataError(f"{vel}: no .bin scans")
        for f in self.files:
            size = f.stat().st_size
            if size % 16:
                raise DataError(f"{f}: truncated scan: {size} bytes is not a multiple of 16 "
                                f"(float32 x, y, z, reflectance)")
            if size == 0:
                raise DataError(f"{f}: empty scan (0 bytes)")
        self.lines = self._line_numbers(p.partial)
        self.tr = self._read_tr(Path(p.calib).expanduser() if p.calib else root / "calib.txt")
        self._times = self._read_times(root / "times.txt")
        self._poses = self._read_poses(p.poses)

    def _line_numbers(self, partial: bool) -> np.ndarray:
        if not partial:
            return np.arange(len(self.files))
        try:
            return np.array([int(f.stem) for f in self.files])
        except ValueError as exc:
            raise DataError(f"{self.root / 'velodyne'}: partial=true needs scans named by frame "
                            f"number (000123.bin); {exc}") from exc

    def _per_scan(self, path: Path, what: str, values: np.ndarray) -> np.ndarray:
        """Pick each scan's line, checking that there is one (or one per scan)."""
        p = self.params
        if not p.partial:
            if len(values) != len(self.files):
                raise DataError(f"{path}: {len(values)} {what} but {len(self.files)} scans in "
                                f"{self.root / 'velodyne'}; there must be exactly one line per "
                                f"scan (pass partial=true if the scans are a numbered subset)")
            return values
        if self.lines.max() >= len(values):
            raise DataError(f"{path}: {len(values)} {what}, but scan number "
                            f"{int(self.lines.max())} needs line {int(self.lines.max()) + 1}")
        return values[self.lines]

    def _read_tr(self, calib: Path) -> np.ndarray:
        p = self.params
        try:
            return read_calib_tr(calib)
        except DataError:
            if not (p.published_tr and calib.is_file()):
                raise
        seq = p.sequence or self.root.name
        logger.warning("%s has no Tr line; using the published KITTI Tr of sequence %s",
                       calib, seq)
        return published_tr(seq)

    def _read_times(self, path: Path) -> np.ndarray | None:
        if not path.is_file():
            logger.info("%s: no times.txt; timestamps unknown", self.root)
            return None
        return self._per_scan(path, "timestamps", read_times(path))

    def _read_poses(self, override: str | None) -> np.ndarray | None:
        candidates = [Path(override).expanduser()] if override else [
            self.root / "poses.txt", self.root.parent.parent / "poses" / f"{self.root.name}.txt"]
        for path in candidates:
            if override or path.is_file():
                cam = self._per_scan(path, "poses", read_kitti_poses(path))
                return camera_to_lidar_poses(cam, self.tr)
        logger.info("%s: no poses file found; poses unknown", self.root)
        return None

    def __len__(self) -> int:
        return len(self.files)

    def __getitem__(self, index: int) -> Frame:
        i = check_index(index, len(self))
        pts = read_bin(self.files[i], columns=4)
        t = float(self._times[i]) if self._times is not None else None
        pose = self._poses[i].copy() if self._poses is not None else None
        return Frame(index=i, points=pts, timestamp=t, pose=pose)

    @property
    def poses(self) -> np.ndarray | None:
        """``(N, 4, 4)`` LiDAR-frame poses (``inv(Tr) @ P_cam @ Tr``), or None."""
        return None if self._poses is None else self._poses.copy()

    @property
    def timestamps(self) -> np.ndarray | None:
        """Seconds from ``times.txt``, or None."""
        return None if self._times is None else self._times.copy()


def check_index(index: int, n: int) -> int:
    """Normalise a possibly negative frame index, raising IndexError when out of range."""
    i = int(index)
    if i < 0:
        i += n
    if not 0 <= i < n:
        raise IndexError(f"frame {index} out of range for {n} frames")
    return i
