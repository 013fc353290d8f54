"""``seqlpd run --online``: feed a dataset frame by frame through a :class:`LoopDetector`."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from seqlpd.assembly import ConfigSource, assemble
from seqlpd.core.dataset import Dataset
from seqlpd.online.detector import LoopDetector
from seqlpd.online.params import OnlineClosure
from seqlpd.run_folder import RunFolder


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


def run_online(config: ConfigSource, data: str | Path | None, out: Path, *,
               verifier: str | None = None, **online: Any) -> tuple[Path, dict[str, Any]]:
    """Run a config online over a dataset; write closures, pose graph and the saved map.

    ``verifier`` and ``online`` override the config only where given.
    """
    from seqlpd.config.loader import load_config
    from seqlpd.export import write_closures_csv, write_g2o, write_kitti_poses

    cfg, resolved = load_config(config)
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
        metrics = {"n_frames": len(dataset), "n_closures": len(closures),
                   "stats": vars(det.stats),
                   "ms_per_frame": {"median": float(np.median(ms)),
                                    "p95": float(np.percentile(ms, 95))}}
        folder.write_json("metrics.json", metrics)
        folder.write_yaml("config.yaml", resolved)
        return folder.finish(), metrics
    except BaseException:
        folder.abandon()
        raise
