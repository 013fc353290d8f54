"""Closures judged by their pose: a verified closure is right when its relative pose lies
within a translation and a rotation tolerance of the ground truth's.

The verifier's pose maps query points into the match frame, so the truth is
``inv(pose[match]) @ pose[query]``; the error is the residual ``inv(truth) @ estimate``.
Ground truth has errors of its own (KITTI's are off by about a metre at some revisits), so
the tolerances are parameters (``evaluation.pose_translation_m`` and ``pose_rotation_deg``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from seqlpd.types import Closure


def pose_errors(estimates: np.ndarray, queries: np.ndarray, matches: np.ndarray,
                poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Translation (m) and rotation (degrees) errors of ``(K, 4, 4)`` relative poses."""
    est = np.asarray(estimates, dtype=np.float64).reshape(-1, 4, 4)
    truth = np.linalg.inv(poses[matches]) @ poses[queries]
    d = np.linalg.inv(truth) @ est
    trace = np.trace(d[:, :3, :3], axis1=1, axis2=2)
    rot = np.degrees(np.arccos(np.clip((trace - 1.0) / 2.0, -1.0, 1.0)))
    return np.linalg.norm(d[:, :3, 3], axis=1), rot


def pose_metrics(closures: Sequence[Closure], poses: np.ndarray, query_has_loop: np.ndarray,
                 place_ok: np.ndarray, *, translation_m: float, rotation_deg: float
                 ) -> dict[str, Any]:
    """Pose precision and recall of the accepted closures that carry a relative pose.

    ``place_ok[k]`` says whether closure ``k`` is right by the place criterion (the radius).
    Precision is over closures with a pose; recall is over the queries that have a loop.
    """
    with_pose = [(k, c) for k, c in enumerate(closures) if c.accepted and
                 c.relative_pose is not None]
    n_loops = int(np.sum(query_has_loop))
    if not with_pose:
        return {"n_verified": 0, "pose_precision": float("nan"), "pose_recall": 0.0,
                "translation_tolerance_m": translation_m, "rotation_tolerance_deg": rotation_deg}
    idx = np.array([k for k, _ in with_pose], dtype=np.int64)
    q = np.array([c.query for _, c in with_pose], dtype=np.int64)
    m = np.array([c.match for _, c in with_pose], dtype=np.int64)
    est = np.stack([np.asarray(c.relative_pose) for _, c in with_pose])
    trans, rot = pose_errors(est, q, m, poses)
    ok = (trans <= translation_m) & (rot <= rotation_deg)
    found = np.zeros(len(query_has_loop), dtype=bool)
    found[q[ok & np.asarray(query_has_loop)[q]]] = True
    return {
        "n_verified": len(with_pose),
        "n_pose_correct": int(ok.sum()),
        "pose_precision": float(ok.mean()),
        "place_precision": float(np.asarray(place_ok)[idx].mean()),
        "pose_recall": float(found.sum() / n_loops) if n_loops else float("nan"),
        "translation_error_m": _summary(trans),
        "rotation_error_deg": _summary(rot),
        "translation_tolerance_m": translation_m,
        "rotation_tolerance_deg": rotation_deg,
    }


def _summary(x: np.ndarray) -> dict[str, float]:
    return {"median": float(np.median(x)), "p95": float(np.percentile(x, 95)),
            "max": float(np.max(x))}
