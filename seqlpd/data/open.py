"""``open_dataset``: a reader chosen by registered name, or guessed from a path."""

from __future__ import annotations

import logging
import os
from pathlib import Path
from typing import Any

from seqlpd.core.dataset import Dataset
from seqlpd.data.formats import SCAN_EXTENSIONS
from seqlpd.errors import DataError

logger = logging.getLogger(__name__)

#: File extensions handed to kiss-icp, and the dataloader that reads each.
_KISS_FILES = {".bag": "rosbag", ".mcap": "mcap", ".db3": "rosbag"}


def guess_reader(path: str | os.PathLike[str]) -> str:
    """The registered dataset name that should read ``path``, or a DataError saying why."""
    p = Path(path).expanduser()
    if not p.exists():
        raise DataError(f"{p}: no such file or folder")
    if p.is_file():
        if p.suffix.lower() in _KISS_FILES:
            return "kiss"
        raise DataError(f"{p}: a single file is not a dataset; give its folder (scans: "
                        f"{', '.join(SCAN_EXTENSIONS)}) or a .bag/.mcap recording")
    if (p / "velodyne").is_dir():
        return "kitti"
    if any(p.glob("pointcloud_locations_*.csv")):
        return "pnv_run"
    if any(f.suffix.lower() in SCAN_EXTENSIONS for f in p.iterdir()):
        return "folder"
    if any(f.suffix.lower() in (".bag", ".mcap", ".db3") for f in p.iterdir()):
        return "kiss"
    raise DataError(f"{p}: cannot tell the dataset format: no velodyne/ folder (KITTI), no "
                    f"pointcloud_locations_*.csv (PointNetVLAD run), no scan files "
                    f"({', '.join(SCAN_EXTENSIONS)}) and no bag; name a reader explicitly")


def open_dataset(path_or_name: str | os.PathLike[str], **params: Any) -> Dataset:
    """Open a dataset by registered reader name (``open_dataset("kitti", path=...)``) or by
    path (``open_dataset("runs/00")``), guessing the reader from what the path holds."""
    from seqlpd.plugins.registry import get_registry

    reg = get_registry()
    name = str(path_or_name)
    if name in reg.names("dataset") and not Path(name).exists():
        ds: Dataset = reg.build("dataset", name, **params)
        return ds
    reader = guess_reader(path_or_name)
    if reader == "kiss" and "dataloader" not in params:
        p = Path(path_or_name)
        params = {**params, "dataloader": _KISS_FILES.get(p.suffix.lower(), "rosbag")}
    logger.info("%s: reading as '%s'", path_or_name, reader)
    out: Dataset = reg.build("dataset", reader, path=str(path_or_name), **params)
    return out
