"""``seqlpd run --online``: feed a dataset frame by frame through a :class:`LoopDetector`."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from seqlpd.core.dataset import Dataset
from seqlpd.online.detector import LoopDetector
from seqlpd.online.params import OnlineClosure


def feed_dataset(det: LoopDetector, dataset: Dataset, progress: bool = False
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


def run_online(config: str | Path | dict[str, Any], data: str | Path | None, out: Path, *,
               verifier: str | None = None, **online: Any) -> tuple[Path, dict[str, Any]]:
    """Run a config online over a dataset; write closures, pose graph and the saved map."""
    from seqlpd.export import write_closures_csv, write_g2o, write_kitti_poses
    from seqlpd.pipeline import Pipeline
    from seqlpd.pipeline.outputs import RunFolder

    pipe = Pipeline.from_config(config)
    dataset = pipe.open_dataset(data)
    if "recluster" not in pipe.cfg.online.model_fields_set:
        # A run's results must not depend on when a background re-clustering finishes.
        online.setdefault("recluster", "sync")
    det = LoopDetector.from_config(config, verifier=verifier, **online)
    folder = RunFolder(out, pipe.cfg.name + "_online")
    try:
        closures, ms = feed_dataset(det, dataset, progress=pipe.cfg.runtime.progress)
        det.close()
        write_closures_csv(folder.path / "closures.csv", closures)
        if dataset.poses is not None:
            write_kitti_poses(folder.path / "poses_kitti.txt", dataset.poses)
            write_g2o(folder.path / "graph.g2o", closures, dataset.poses)
        det.save(folder.path / "map.sqlite")
        metrics = {"n_frames": len(dataset), "n_closures": len(closures),
                   "stats": vars(det.stats),
                   "ms_per_frame": {"median": float(np.median(ms)),
                                    "p95": float(np.percentile(ms, 95))}}
        folder.write_json("metrics.json", metrics)
        folder.write_yaml("config.yaml", det.config)
        return folder.finish(), metrics
    except BaseException:
        folder.abandon()
        raise
