"""Writing a simulated sequence in the KITTI odometry layout.

``velodyne/NNNNNN.bin`` (float32 x, y, z, intensity), ``poses.txt`` (camera poses, as KITTI
ships them: ``P_cam = Tr @ P_lidar @ inv(Tr)``), ``times.txt``, ``calib.txt`` (the real
KITTI ``P0..P3`` and ``Tr`` of sequence 00, or of the followed trajectory) and ``world.json``.
Every byte is a function of the parameters only: no dates, no absolute paths.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from seqlpd.errors import InputError

#: the camera projections of KITTI sequence 00, so that KITTI tools find a complete calib.txt
KITTI00_P = {
    "P0": "7.188560000000e+02 0.000000000000e+00 6.071928000000e+02 0.000000000000e+00 "
          "0.000000000000e+00 7.188560000000e+02 1.852157000000e+02 0.000000000000e+00 "
          "0.000000000000e+00 0.000000000000e+00 1.000000000000e+00 0.000000000000e+00",
    "P1": "7.188560000000e+02 0.000000000000e+00 6.071928000000e+02 -3.861448000000e+02 "
          "0.000000000000e+00 7.188560000000e+02 1.852157000000e+02 0.000000000000e+00 "
          "0.000000000000e+00 0.000000000000e+00 1.000000000000e+00 0.000000000000e+00",
    "P2": "7.188560000000e+02 0.000000000000e+00 6.071928000000e+02 4.538225000000e+01 "
          "0.000000000000e+00 7.188560000000e+02 1.852157000000e+02 -1.130887000000e-01 "
          "0.000000000000e+00 0.000000000000e+00 1.000000000000e+00 3.779761000000e-03",
    "P3": "7.188560000000e+02 0.000000000000e+00 6.071928000000e+02 -3.372877000000e+02 "
          "0.000000000000e+00 7.188560000000e+02 1.852157000000e+02 2.369057000000e+00 "
          "0.000000000000e+00 0.000000000000e+00 1.000000000000e+00 4.915215000000e-03",
}


def _row(values: np.ndarray) -> str:
    return " ".join(f"{float(v):.12e}" for v in values)


def write_scan(folder: Path, index: int, points: np.ndarray) -> None:
    """Write one scan as little-endian float32 ``(N, 4)``."""
    np.ascontiguousarray(points, dtype="<f4").tofile(folder / "velodyne" / f"{index:06d}.bin")


def write_metadata(folder: Path, lidar_poses: np.ndarray, times: np.ndarray, tr: np.ndarray,
                   meta: dict[str, Any]) -> None:
    """Write poses.txt (camera convention), times.txt, calib.txt and world.json."""
    cam = tr @ lidar_poses @ np.linalg.inv(tr)
    (folder / "poses.txt").write_text("".join(_row(p[:3, :].ravel()) + "\n" for p in cam))
    (folder / "times.txt").write_text("".join(f"{t:.6e}\n" for t in times))
    calib = [f"{k}: {v}\n" for k, v in KITTI00_P.items()] + [f"Tr: {_row(tr[:3, :].ravel())}\n"]
    (folder / "calib.txt").write_text("".join(calib))
    (folder / "world.json").write_text(json.dumps(meta, indent=2, sort_keys=True) + "\n")


def prepare(folder: Path, *, overwrite: bool) -> None:
    """Create ``folder/velodyne``; refuse a non-empty folder unless ``overwrite``."""
    if folder.exists() and not folder.is_dir():
        raise InputError(f"{folder}: exists and is not a folder")
    if folder.is_dir() and any(folder.iterdir()) and not overwrite:
        raise InputError(f"{folder}: folder is not empty; choose a new folder or pass "
                         "overwrite=True (--overwrite)")
    (folder / "velodyne").mkdir(parents=True, exist_ok=True)
    if overwrite:
        for old in (folder / "velodyne").glob("*.bin"):
            old.unlink()
