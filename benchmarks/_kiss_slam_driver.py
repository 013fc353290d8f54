"""KISS-SLAM (PyPI ``kiss-slam`` 0.0.2) over a folder of scans, as its own pipeline runs it.

This script runs inside KISS-SLAM's environment, not seqlpd's (open3d and map_closures pin
numpy below seqlpd's); ``bench_kiss_slam.py`` calls it. It mirrors
``kiss_slam/pipeline.py``'s ``_run_pipeline``: every scan through ``KissSLAM.process_scan``
(timed per scan, as the pipeline times it), the last local map closed, then the
fine-grained optimisation for one pose per scan. Config: KISS-SLAM's defaults.

    python benchmarks/_kiss_slam_driver.py SCANS_DIR OUT.npz

``SCANS_DIR`` holds ``000000.npy``, ``000001.npy``, ... (``(N, 3)`` float points); ``OUT.npz``
gets ``poses`` (``(N, 4, 4)``), ``ms`` (per scan), ``closures`` (local-map id pairs) with
their ``constraints``, and each local map's id and first scan (``map_ids``, ``map_starts``).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np


def main() -> None:
    """Run KISS-SLAM over the scans and write poses, per-scan times and closures."""
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("scans", type=Path)
    ap.add_argument("out", type=Path)
    args = ap.parse_args()
    from kiss_slam.config import load_config
    from kiss_slam.slam import KissSLAM

    files = sorted(args.scans.glob("*.npy"))
    if not files:
        raise SystemExit(f"{args.scans}: no .npy scans")
    slam = KissSLAM(load_config(None))
    constraints: list[np.ndarray] = []
    compute = slam.closer.compute

    def recording(*a: object) -> tuple[bool, int, int, np.ndarray]:
        found = compute(*a)
        if found[0]:
            constraints.append(np.asarray(found[3], np.float64))
        return found

    slam.closer.compute = recording  # keep each accepted closure's constraint for scoring
    ms = np.zeros(len(files))
    no_stamps = np.array([])
    for i, f in enumerate(files):
        scan = np.load(f).astype(np.float64)
        t0 = time.perf_counter()
        slam.process_scan(scan, no_stamps)
        ms[i] = (time.perf_counter() - t0) * 1e3
    t0 = time.perf_counter()
    slam.generate_new_node()
    slam.local_map_graph.erase_last_local_map()
    poses, _ = slam.fine_grained_optimization()
    final_s = time.perf_counter() - t0
    maps = list(slam.local_map_graph.local_maps())
    starts = np.cumsum([0] + [len(m.local_trajectory) - 1 for m in maps[:-1]])
    np.savez(args.out, poses=np.asarray(poses), ms=ms, final_s=final_s,
             closures=np.asarray(slam.get_closures(), dtype=np.int64).reshape(-1, 2),
             constraints=np.asarray(constraints).reshape(-1, 4, 4),
             map_ids=np.asarray([m.id for m in maps], np.int64), map_starts=starts)


if __name__ == "__main__":
    main()
