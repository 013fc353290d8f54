"""Checks of what a SLAM system hands the online detector: timestamps and point clouds.

Each bad value is an :class:`~seqlpd.errors.InputError` naming it, before the detector's state
changes; points with NaN or inf coordinates are the one thing repaired (dropped and counted),
as a LiDAR driver emits them for beams without a return.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from seqlpd.errors import InputError

logger = logging.getLogger(__name__)


def check_timestamp(t: Any) -> float:
    """A finite scalar number of seconds."""
    if np.ndim(t) != 0:
        raise InputError(f"timestamp must be one number of seconds, got shape {np.shape(t)}")
    # float() would read "12.5" and True, and drop the imaginary part of a complex number.
    if isinstance(t, (str, bytes)) or np.asarray(t).dtype.kind in "bcUSV":
        raise InputError(f"timestamp must be a real number of seconds, got "
                         f"{type(t).__name__} {t!r}")
    try:
        ts = float(t)
    except (TypeError, ValueError) as exc:
        raise InputError(f"timestamp must be a number of seconds, got {t!r}") from exc
    if not np.isfinite(ts):
        raise InputError(f"timestamp must be finite, got {t!r}")
    return ts


def clean_points(points: Any) -> tuple[np.ndarray, int]:
    """``(N, 3+)`` real points as float32, without the rows holding NaN or inf coordinates;
    returns them and how many rows were dropped."""
    arr = np.asarray(points)
    if arr.ndim != 2 or arr.shape[1] < 3:
        raise InputError(f"points have shape {arr.shape}; expected (N, 3) or (N, 4)")
    if not (np.issubdtype(arr.dtype, np.floating) or np.issubdtype(arr.dtype, np.integer)):
        raise InputError(f"points have dtype {arr.dtype}; expected real numbers (float32)")
    xyz = arr[:, :3]
    if np.isfinite(xyz).all():  # the common case, several times faster than a row mask
        return np.ascontiguousarray(arr, dtype=np.float32), 0
    ok = np.isfinite(xyz[:, 0]) & np.isfinite(xyz[:, 1]) & np.isfinite(xyz[:, 2])
    n_bad = int((~ok).sum())
    if n_bad:
        logger.warning("dropped %d points with NaN or inf coordinates", n_bad)
        arr = arr[ok]
    return np.ascontiguousarray(arr, dtype=np.float32), n_bad
