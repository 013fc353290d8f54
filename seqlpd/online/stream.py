"""``seqlpd run --online``: feed a dataset frame by frame through a :class:`LoopDetector`."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from seqlpd.assembly import ConfigSource, assemble
from seqlpd.config.schema import EvaluationConfig
from seqlpd.core.dataset import Dataset
from seqlpd.online.detector import LoopDetector
from seqlpd.online.params import OnlineClosure
from seqlpd.run_folder import RunFolder, check_results_root


def feed_dataset(det: LoopDetector, dataset: Dataset[Any], progress: bool = False
                 ) -> tuple[list[OnlineClosure], np.ndarray]:
    """Add every frame in order (with its timestamp and pose); return closures and ms/frame."""
    from tqdm import tqdm

    closures: list[OnlineClosure] = []
    ms = np.empty(len(dataset))
    for i in tqdm(range(len(dataset)), desc="online", unit="frame", disable=not progress,
                  leave=False):
        frame = dataset[i]
        t0 = time.perf_counter()
        closures += det.add(frame.points, timestamp=frame.timestamp, pose=frame.pose)
        ms[i] = (time.perf_counter() - t0) * 1000.0
    return closures, ms


def closure_metrics(closures: list[OnlineClosure], dataset: Dataset[Any],
                    cfg: EvaluationConfig) -> dict[str, Any]:
    """Place precision of the closures and, for verified ones, pose precision and recall."""
    from seqlpd.data.groundtruth import loop_ground_truth
    from seqlpd.eval.poses import pose_metrics

    assert dataset.poses is not None
    poses = np.asarray(dataset.poses)
    gt = loop_ground_truth(poses, radius=cfg.radius, min_gap_frames=cfg.min_gap_frames,
                           min_gap_seconds=cfg.min_gap_seconds, timestamps=dataset.timestamps)
    q = np.array([c.query for c in closures], np.int64)
    m = np.array([c.match for c in closures], np.int64)
    place_ok = gt.is_match(q, m) if len(q) else np.zeros(0, bool)
    out: dict[str, Any] = {
        "place_precision": float(place_ok.mean()) if len(q) else float("nan"),
        "n_loop_queries": gt.n_loop_frames,
        "place_recall": float(np.unique(q[place_ok]).size / max(gt.n_loop_frames, 1))}
    if any(c.relative_pose is not None for c in closures):
        out["pose"] = pose_metrics(closures, poses, gt.query_has_loop, place_ok,
                                   translation_m=cfg.pose_translation_m,
                                   rotation_deg=cfg.pose_rotation_deg)
    return out


def run_online(config: ConfigSource, data: str | Path | None, out: Path, *,
               verifier: str | None = None, **online: Any) -> tuple[Path, dict[str, Any]]:
    """Run a config online over a dataset; write closures, pose graph and the saved map.

    ``verifier`` and ``online`` override the config only where given.
    """
    from seqlpd.config.loader import load_config
    from seqlpd.export import write_closures_csv, write_g2o, write_kitti_poses

    cfg, resolved = load_config(config)
    check_results_root(out)
    assembly = assemble(cfg, verifier=verifier, **online)
    dataset = assembly.open_dataset(data)
    det = LoopDetector.from_assembly(assembly)
    folder = RunFolder(out, cfg.name + "_online")
    try:
        closures, ms = feed_dataset(det, dataset, progress=cfg.runtime.progress)
        det.close()
        write_closures_csv(folder.path / "closures.csv", closures)
        if dataset.poses is not None:
            write_kitti_poses(folder.path / "poses_kitti.txt", dataset.poses)
            write_g2o(folder.path / "graph.g2o", closures, dataset.poses)
        det.save(folder.path / "map.sqlite")
        metrics: dict[str, Any] = {
            "n_frames": len(dataset), "n_closures": len(closures), "stats": vars(det.stats),
            "ms_per_frame": {"median": float(np.median(ms)),
                             "p95": float(np.percentile(ms, 95))}}
        if dataset.poses is not None:
            metrics.update(closure_metrics(closures, dataset, cfg.evaluation))
        return folder.publish(metrics, resolved), metrics
    except BaseException:
        folder.abandon()
        raise
