"""Absolute trajectory error: positions aligned by the rigid motion (no scale) that fits them
best in the least-squares sense (Umeyama, 1991), then the RMSE of the position differences,
as evo's ``evo_ape --align`` computes it."""

from __future__ import annotations

import numpy as np

from seqlpd.errors import InputError


def align_rigid(estimate: np.ndarray, truth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation ``R`` and translation ``t`` minimising ``sum |R e_i + t - g_i|^2`` over
    ``(N, 3)`` positions."""
    e, g = np.asarray(estimate, np.float64), np.asarray(truth, np.float64)
    me, mg = e.mean(axis=0), g.mean(axis=0)
    u, _, vt = np.linalg.svd((g - mg).T @ (e - me))
    s = np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))])  # a rotation, not a reflection
    r = u @ s @ vt
    return r, mg - r @ me


def aligned_errors(estimate: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """``(N, 3)`` position errors of ``(N, 4, 4)`` estimated poses against ``(N, 4, 4)``
    ground truth, after rigid alignment of the positions."""
    e, g = np.asarray(estimate, np.float64), np.asarray(truth, np.float64)
    if e.ndim != 3 or e.shape[1:] != (4, 4) or e.shape != g.shape or len(e) < 3:
        raise InputError(f"ATE: expected two (N, 4, 4) trajectories of equal length N >= 3, "
                         f"got shapes {e.shape} and {g.shape}")
    r, t = align_rigid(e[:, :3, 3], g[:, :3, 3])
    return e[:, :3, 3] @ r.T + t - g[:, :3, 3]


def ate_rmse(estimate: np.ndarray, truth: np.ndarray) -> float:
    """ATE (metres): the RMSE of :func:`aligned_errors`."""
    d = aligned_errors(estimate, truth)
    return float(np.sqrt((d * d).sum(axis=1).mean()))


def ate_by_axis(estimate: np.ndarray, truth: np.ndarray) -> dict[str, float]:
    """The ATE split into its planar (x, y) and vertical (z) parts, metres."""
    d = aligned_errors(estimate, truth)
    return {"planar": float(np.sqrt((d[:, :2] ** 2).sum(axis=1).mean())),
            "vertical": float(np.sqrt((d[:, 2] ** 2).mean()))}
