"""What ``seqlpd slam`` writes and measures: the corrected and odometry trajectories (KITTI
and TUM pose files that evo reads), the graph, the closures, trajectory plots and, when the
dataset has ground truth, the absolute trajectory error of both and the closures' accuracy."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from seqlpd.config.schema import EvaluationConfig
from seqlpd.eval.trajectory import aligned_errors, ate_by_axis, ate_rmse
from seqlpd.online.params import OnlineClosure
from seqlpd.slam.pose_graph import PoseGraph

#: A closure is right when its relative pose is within these of the ground truth's.
RIGHT_TRANSLATION_M = 1.0
RIGHT_ROTATION_DEG = 2.0


def slam_metrics(dataset: Any, graph: PoseGraph, closures: list[OnlineClosure],
                 ms: dict[str, np.ndarray], wall_s: float,
                 evaluation: EvaluationConfig, *,
                 overlapped: dict[str, np.ndarray] | None = None) -> dict[str, Any]:
    """Counts, per-stage time per scan and, with ground truth, ATE and right closures.

    ``total`` adds up the loop's stages ``ms``; ``overlapped`` times (the registration itself,
    which may run beside them in another process) are reported beside them, not added.
    """
    verified = [c for c in closures if c.relative_pose is not None]
    total = sum(ms.values())
    out: dict[str, Any] = {
        "n_frames": len(graph), "n_closures": len(verified),
        "n_loop_edges_kept": int((graph.loop_weights > 0.5).sum()) if len(graph.loop_weights)
        else len(graph.loops),
        "wall_s": wall_s,
        "ms_per_scan": {k: {"median": float(np.median(v)), "mean": float(np.mean(v))}
                        for k, v in {**ms, **(overlapped or {}), "total": total}.items()},
        "correction_m": graph.correction}
    poses = getattr(dataset, "poses", None)
    if poses is not None and len(graph) >= 3:
        from seqlpd.eval.poses import pose_errors

        truth = np.asarray(poses, np.float64)
        odo, cor = np.stack(graph.odometry), graph.poses
        out["ate_odometry_m"] = ate_rmse(odo, truth)
        out["ate_corrected_m"] = ate_rmse(cor, truth)
        out["ate_by_axis_m"] = {"odometry": ate_by_axis(odo, truth),
                                "corrected": ate_by_axis(cor, truth)}
        if verified:
            est = np.stack([np.asarray(c.relative_pose) for c in verified])
            q = np.array([c.query for c in verified])
            m = np.array([c.match for c in verified])
            dt, dr = pose_errors(est, q, m, truth)
            right = (dt <= RIGHT_TRANSLATION_M) & (dr <= RIGHT_ROTATION_DEG)
            out["n_closures_right"] = int(right.sum())
        else:
            out["n_closures_right"] = 0
        out["closure_right_tolerance"] = {"translation_m": RIGHT_TRANSLATION_M,
                                          "rotation_deg": RIGHT_ROTATION_DEG}
    return out


def write_outputs(folder: Path, dataset: Any, graph: PoseGraph, closures: list[OnlineClosure],
                  *, plots: bool) -> None:
    """Pose files, graph, closures and (``plots``) the trajectories against the truth."""
    from seqlpd.export import write_closures_csv

    ts = getattr(dataset, "timestamps", None)
    graph.write(folder, timestamps=None if ts is None else np.asarray(ts))
    write_closures_csv(folder / "closures.csv", closures)
    if plots:
        plot_trajectories(folder / "trajectories.png", graph,
                          getattr(dataset, "poses", None))


def plot_trajectories(path: Path, graph: PoseGraph, truth: np.ndarray | None) -> None:
    """Top view of the odometry and corrected trajectories, each aligned to the truth."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 6))
    tracks = {"odometry": np.stack(graph.odometry), "corrected": graph.poses}
    xy = {k: v[:, :3, 3] for k, v in tracks.items()}
    labels = {k: k for k in tracks}
    if truth is not None:
        g = np.asarray(truth)[:, :3, 3]
        ax.plot(g[:, 0], g[:, 1], "k-", lw=1.5, label="ground truth")
        for k, poses in tracks.items():
            err = aligned_errors(poses, truth)
            xy[k] = g + err
            labels[k] = f"{k} (ATE {np.sqrt((err * err).sum(axis=1).mean()):.2f} m)"
    odo, cor = xy["odometry"], xy["corrected"]
    ax.plot(odo[:, 0], odo[:, 1], "r--", lw=1, label=labels["odometry"])
    ax.plot(cor[:, 0], cor[:, 1], "b-", lw=1, label=labels["corrected"])
    for q, m, _ in graph.loops:
        ax.plot(*np.c_[cor[q, :2], cor[m, :2]], "g-", lw=0.3, alpha=0.5)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(loc="best", fontsize=8)
    ax.set_title(f"{len(graph)} keyframes, {len(graph.loops)} loop edges")
    fig.tight_layout()
    tmp = path.with_name(path.stem + ".tmp.png")
    fig.savefig(tmp, dpi=120)
    plt.close(fig)
    tmp.replace(path)
