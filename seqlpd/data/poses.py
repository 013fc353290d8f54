"""Text files beside scans: KITTI poses, ``calib.txt`` and ``times.txt``."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from seqlpd.errors import DataError


def _read_text(p: Path) -> str:
    try:
        return p.read_text()
    except OSError as exc:
        raise DataError(f"{p}: cannot read file ({exc.strerror})") from exc
    except UnicodeDecodeError as exc:
        raise DataError(f"{p}: not a text file ({exc})") from exc


def read_kitti_poses(path: str | os.PathLike[str]) -> np.ndarray:
    """Read a KITTI poses file: one pose per line, 12 (row-major 3x4) or 16 numbers.

    Returns ``(N, 4, 4)`` float64. The file's frame (camera or LiDAR) is not changed. A line
    that is not a rigid transform (a scaled, sheared or mirrored rotation, a bottom row other
    than ``0 0 0 1``) is a DataError naming it.
    """
    p = Path(path)
    rows = []
    linenos = []
    for lineno, line in enumerate(_read_text(p).splitlines(), start=1):
        if not line.strip():
            continue
        try:
            vals = [float(v) for v in line.split()]
        except ValueError as exc:
            raise DataError(f"{p}: line {lineno}: not numeric: {line[:60]!r}") from exc
        if len(vals) not in (12, 16):
            raise DataError(f"{p}: line {lineno} has {len(vals)} numbers; a KITTI pose has 12 "
                            f"(3x4 row-major) or 16 (4x4)")
        if len(vals) == 16 and not np.allclose(vals[12:], [0.0, 0.0, 0.0, 1.0], rtol=0,
                                               atol=1e-6):
            raise DataError(f"{p}: line {lineno} is a 4x4 pose whose bottom row is "
                            f"{' '.join(f'{v:g}' for v in vals[12:])}, not 0 0 0 1; a pose is "
                            f"a rotation and a translation (or give the 12 numbers of its "
                            f"3x4 top rows)")
        rows.append(vals[:12])
        linenos.append(lineno)
    if not rows:
        raise DataError(f"{p}: poses file is empty")
    arr = np.asarray(rows, dtype=np.float64).reshape(-1, 3, 4)
    if not np.isfinite(arr).all():
        bad = int(np.flatnonzero(~np.isfinite(arr).reshape(len(arr), -1).all(axis=1))[0]) + 1
        raise DataError(f"{p}: pose {bad} holds NaN or inf")
    _check_rigid_rows(arr, linenos, p)
    out = np.tile(np.eye(4), (arr.shape[0], 1, 1))
    out[:, :3, :] = arr
    return out


def _check_rigid_rows(arr: np.ndarray, linenos: list[int], p: Path) -> None:
    """Refuse a pose whose rotation is not orthonormal with determinant +1 (a scaled, sheared
    or mirrored matrix is not a pose), naming its line."""
    from seqlpd.export.common import rotation_checks

    ortho, det, ok = rotation_checks(arr[:, :, :3])
    bad = np.flatnonzero(~ok)
    if bad.size:
        i = int(bad[0])
        raise DataError(f"{p}: line {linenos[i]} (pose {i + 1}) is not rigid (max |R^T R - I| "
                        f"= {ortho[i]:.3g}, det R = {det[i]:.6g}); a pose is a rotation and a "
                        f"translation: R orthonormal with det +1 ({bad.size} such lines)")


def write_kitti_poses(path: str | os.PathLike[str], poses: np.ndarray) -> None:
    """Write ``(N, 4, 4)`` poses as KITTI 12-number lines."""
    arr = np.asarray(poses, dtype=np.float64)
    np.savetxt(Path(path), arr[:, :3, :].reshape(len(arr), 12), fmt="%.9e")


#: The velodyne-to-camera ``Tr`` published in the KITTI odometry calib files, by recording
#: day: 00-02 were recorded on 2011-10-03, 04-10 on 2011-09-30. Used only on request, for
#: copies of KITTI whose calib.txt lost its Tr line.
_TR_2011_10_03 = (4.276802385584e-04, -9.999672484946e-01, -8.084491683471e-03,
                  -1.198459927713e-02, -7.210626507497e-03, 8.081198471645e-03,
                  -9.999413164504e-01, -5.403984729748e-02, 9.999738645903e-01,
                  4.859485810390e-04, -7.206933692422e-03, -2.921968648686e-01)
_TR_2011_09_30 = (-1.857739385241e-03, -9.999659513510e-01, -8.039975204516e-03,
                  -4.784029760483e-03, -6.481465826011e-03, 8.051860151134e-03,
                  -9.999466081774e-01, -7.337429464231e-02, 9.999773098287e-01,
                  -1.805528627661e-03, -6.496203536139e-03, -3.339968064433e-01)
PUBLISHED_TR: dict[str, tuple[float, ...]] = {
    **{f"{i:02d}": _TR_2011_10_03 for i in (0, 1, 2)},
    **{f"{i:02d}": _TR_2011_09_30 for i in range(4, 11)},
}


def published_tr(sequence: str) -> np.ndarray:
    """The published KITTI ``Tr`` (4x4) of odometry sequence ``sequence`` ("00".."10", not 03)."""
    vals = PUBLISHED_TR.get(sequence)
    if vals is None:
        raise DataError(f"no published KITTI Tr is known for sequence {sequence!r}; known: "
                        f"{', '.join(sorted(PUBLISHED_TR))}")
    tr = np.eye(4)
    tr[:3, :] = np.asarray(vals).reshape(3, 4)
    return tr


def read_calib_tr(path: str | os.PathLike[str]) -> np.ndarray:
    """The 4x4 velodyne-to-camera transform ``Tr`` from a KITTI ``calib.txt``."""
    p = Path(path)
    if not p.is_file():
        raise DataError(f"{p}: missing calib.txt; KITTI needs its 'Tr:' line (velodyne to "
                        f"camera) to turn camera poses into LiDAR poses")
    for line in _read_text(p).splitlines():
        key, _, rest = line.partition(":")
        if key.strip() in ("Tr", "Tr_velo_to_cam"):
            try:
                vals = np.array([float(v) for v in rest.split()], dtype=np.float64)
            except ValueError as exc:
                raise DataError(f"{p}: line {key.strip()!r} is not numeric") from exc
            if vals.size != 12:
                raise DataError(f"{p}: {key.strip()} has {vals.size} numbers, expected 12")
            tr = np.eye(4)
            tr[:3, :] = vals.reshape(3, 4)
            return tr
    raise DataError(f"{p}: no 'Tr:' line (velodyne to camera transform) in calib.txt; add it, "
                    f"or for a KITTI odometry sequence pass published_tr=true to use the "
                    f"published calibration of that sequence")


def camera_to_lidar_poses(camera_poses: np.ndarray, tr: np.ndarray) -> np.ndarray:
    """LiDAR poses ``inv(Tr) @ P_cam @ Tr`` from KITTI camera poses and ``Tr`` (velo->cam)."""
    return np.linalg.inv(tr) @ np.asarray(camera_poses, dtype=np.float64) @ tr


def read_times(path: str | os.PathLike[str]) -> np.ndarray:
    """Read one timestamp (seconds) per line."""
    p = Path(path)
    try:
        vals = [float(v) for v in _read_text(p).split()]
    except ValueError as exc:
        raise DataError(f"{p}: timestamps must be one number per line ({exc})") from exc
    t = np.asarray(vals, dtype=np.float64)
    if t.size and not np.isfinite(t).all():
        raise DataError(f"{p}: timestamps hold NaN or inf")
    if t.size > 1 and (np.diff(t) < 0).any():
        i = int(np.flatnonzero(np.diff(t) < 0)[0]) + 1
        raise DataError(f"{p}: timestamps go backwards at line {i + 1} ({t[i - 1]} -> {t[i]}); "
                        f"they must be non-decreasing")
    return t


def check_count(path: Path, what: str, count: int, n_scans: int, scans_where: Path) -> None:
    """Raise when a per-frame file does not have one line per scan."""
    if count != n_scans:
        raise DataError(f"{path}: {count} {what} but {n_scans} scans in {scans_where}; "
                        f"there must be exactly one line per scan")
