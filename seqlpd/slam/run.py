"""``seqlpd slam``: KISS-ICP odometry, seqlpd's verified closures and a pose graph, scan by
scan, with the corrected trajectory written beside the odometry's.

Each scan is registered by the odometry; the scan and its odometry pose go to the
:class:`~seqlpd.online.LoopDetector` (so a sequence window in metres works), and every
verified closure becomes a loop edge, after which the graph is optimised. Results go to
``<out>/<name>_slam/<timestamp>/``.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Any

import numpy as np

from seqlpd.assembly import ConfigSource, assemble
from seqlpd.core.dataset import Dataset
from seqlpd.descriptors.threads import single_threaded_blas
from seqlpd.errors import ConfigError
from seqlpd.online.detector import LoopDetector
from seqlpd.online.params import OnlineClosure
from seqlpd.run_folder import RunFolder, check_results_root
from seqlpd.slam.heap import retained_heap
from seqlpd.slam.kiss import SLAM_MAX_POINTS_PER_VOXEL, SLAM_VOXEL_SIZE
from seqlpd.slam.odometry import Odometry, make_odometry
from seqlpd.slam.pose_graph import (
    DEVIATION_MAX_DRIFT,
    LEVEL_MIN_DRIFT,
    LEVEL_SIGMA,
    ODOMETRY_DEVIATION,
    PoseGraph,
)

logger = logging.getLogger(__name__)


#: Scans between optimisations while loop edges are pending: one optimisation of a long
#: drive's graph takes seconds, so it runs at most this often (and once at the end).
OPTIMIZE_EVERY = 50


def feed(dataset: Any, odometry: Odometry, det: LoopDetector, graph: PoseGraph,
         *, progress: bool
         ) -> tuple[list[OnlineClosure], dict[str, np.ndarray], np.ndarray]:
    """Every scan through odometry, detector and graph; closures, per-stage ms/scan and the
    registration's own ms/scan.

    The next scan is read while the odometry registers this one, and submitted as soon as
    this one's pose is back, before this one goes to the detector: an
    :class:`~seqlpd.slam.odometry.OdometryProcess` registers it meanwhile and never waits
    for a read. The stages ``load`` (reading the next scan), ``odometry`` (waiting for
    this scan's pose, then submitting the next scan), ``detector`` and ``graph`` add up to
    the loop's time per scan; the registration itself, wherever it ran, is returned apart.
    """
    from rich.progress import Progress

    n = len(dataset)
    ms = {k: np.zeros(n) for k in ("load", "odometry", "detector", "graph")}
    compute = np.zeros(n)
    closures: list[OnlineClosure] = []
    pending, last = 0, -OPTIMIZE_EVERY
    frame = dataset[0] if n else None
    if frame is not None:
        odometry.submit(frame.points)
    with Progress(disable=not progress, transient=True) as bar:
        task = bar.add_task("slam", total=n)
        for i in range(n):
            t0 = time.perf_counter()
            following = dataset[i + 1] if i + 1 < n else None
            t1 = time.perf_counter()
            pose = odometry.pose()
            compute[i] = odometry.last_ms
            if following is not None:
                odometry.submit(following.points)
            t2 = time.perf_counter()
            assert frame is not None
            found = det.add(frame.points, timestamp=frame.timestamp, pose=pose)
            t3 = time.perf_counter()
            graph.add_pose(pose)
            for c in found:
                if c.relative_pose is not None:
                    graph.add_loop(c.query, c.match, c.relative_pose)
                    pending += 1
            if pending and i - last >= OPTIMIZE_EVERY:
                graph.optimize()
                pending, last = 0, i
            t4 = time.perf_counter()
            closures += found
            for k, (a, b) in {"load": (t0, t1), "odometry": (t1, t2), "detector": (t2, t3),
                              "graph": (t3, t4)}.items():
                ms[k][i] = (b - a) * 1000.0
            bar.update(task, advance=1, description=f"slam: {len(closures)} closures, "
                       f"correction {graph.correction:.2f} m")
            frame = following
    graph.optimize()
    return closures, ms, compute


def run_slam(config: ConfigSource, data: str | Path | None, out: Path, *,
             frames: int | None = None, max_range: float = 100.0,
             odometry_process: bool = True, odometry_threads: int = 1,
             voxel_size: float | None = SLAM_VOXEL_SIZE,
             max_points_per_voxel: int = SLAM_MAX_POINTS_PER_VOXEL,
             level_sigma: float | None = LEVEL_SIGMA,
             level_min_drift: float | None = LEVEL_MIN_DRIFT,
             odometry_deviation: float | None = ODOMETRY_DEVIATION,
             deviation_max_drift: float | None = DEVIATION_MAX_DRIFT,
             retain_heap: bool = True
             ) -> tuple[Path, dict[str, Any]]:
    """Run the SLAM loop over a dataset; write trajectories, closures, graph and metrics.

    ``odometry_process`` runs KISS-ICP in a child process beside the detector (the poses
    are the same either way). ``odometry_threads`` above 1 lets KISS-ICP's registration use
    that many threads: faster, but its poses then vary in the last bits from run to run,
    so the run is no longer reproducible bit for bit. ``voxel_size`` (metres; None:
    ``max_range / 100``, KISS-ICP's rule) and ``max_points_per_voxel`` size KISS-ICP's local
    map: larger voxels or fewer points register faster (the defaults,
    :data:`~seqlpd.slam.kiss.SLAM_VOXEL_SIZE` and ``SLAM_MAX_POINTS_PER_VOXEL``, were chosen
    on the tuning drives). ``level_sigma`` (radians) is the pose
    graph's prior that the sensor's up axis stays near the first scan's, as on a ground
    vehicle (:class:`~seqlpd.slam.pose_graph.PoseGraphParams`); None turns it off.
    ``level_min_drift`` (radians per square root of a keyframe) drops that prior once the
    loop edges show the odometry tilting slower than this; None keeps it whatever the rate.
    ``odometry_deviation`` (metres) widens the odometry edge of a scan whose motion departs
    from the scan before's by more than this (sigmas times the squared ratio), where
    failed registrations lie, while the loops show the odometry tilting slower than
    ``deviation_max_drift`` (radians per square root of a keyframe; None: whatever the
    rate); None gives every edge the same sigmas. ``retain_heap`` keeps freed memory in the
    heap of this process and of the odometry's while the loop runs (:mod:`seqlpd.slam.heap`):
    the same results, fewer page faults.
    """
    from seqlpd.config.loader import load_config
    from seqlpd.slam.report import slam_metrics, write_outputs

    cfg, resolved = load_config(config)
    check_results_root(out)
    # Loop edges need a relative pose: a config without a verifier gets gicp at its defaults.
    assembly = assemble(cfg, verifier=None if cfg.verifier is not None else "gicp")
    dataset: Any = assembly.open_dataset(data)
    if frames is not None:
        dataset = _first(dataset, frames)
    det = LoopDetector.from_assembly(assembly)
    graph = PoseGraph(level_sigma=level_sigma, level_min_drift=level_min_drift,
                      odometry_deviation=odometry_deviation,
                      deviation_max_drift=deviation_max_drift)
    if odometry_threads > 1:
        logger.warning("odometry on %d threads: KISS-ICP's parallel sums depend on thread "
                       "timing, so two runs can differ", odometry_threads)
    odometry = make_odometry(process=odometry_process, max_range=max_range,
                             voxel_size=voxel_size, max_points_per_voxel=max_points_per_voxel,
                             threads=odometry_threads, retain_heap=retain_heap)
    folder = RunFolder(out, cfg.name + "_slam")
    try:
        t0 = time.perf_counter()
        # The odometry process takes one core; a BLAS pool spinning on both would slow it
        # and the detector alike. Each scan's arrays reuse the last scan's pages.
        with single_threaded_blas(), retained_heap(retain_heap):
            closures, ms, compute = feed(dataset, odometry, det, graph,
                                         progress=cfg.runtime.progress)
        det.close()
        wall = time.perf_counter() - t0
        metrics = slam_metrics(dataset, graph, closures, ms, wall, cfg.evaluation,
                               overlapped={"odometry_compute": compute})
        metrics["odometry"] = {"registration": "kiss-icp", "max_range_m": max_range,
                               "voxel_size_m": voxel_size or max_range / 100.0,
                               "max_points_per_voxel": max_points_per_voxel,
                               "threads": odometry_threads, "process": odometry_process,
                               "reproducible": odometry_threads == 1,
                               "retain_heap": retain_heap}
        metrics["pose_graph"] = {**graph.params.model_dump(),
                                 "level_sigma_in_use": graph.level_sigma_in_use,
                                 "odometry_deviation_in_use":
                                     graph.odometry_deviation_in_use,
                                 "odometry_tilt_rate": graph.odometry_tilt_rate}
        write_outputs(folder.path, dataset, graph, closures, plots=cfg.runtime.plots)
        return folder.publish(metrics, resolved), metrics
    except BaseException:
        folder.abandon()
        raise
    finally:
        odometry.close()


class _First:
    """The first ``n`` frames of a dataset (what ``--frames`` runs on)."""

    def __init__(self, inner: Dataset[Any], n: int) -> None:
        self.inner, self.n = inner, min(n, len(inner))

    def __len__(self) -> int:
        return self.n

    def __getitem__(self, index: int) -> Any:
        return self.inner[range(self.n)[index]]

    @property
    def poses(self) -> np.ndarray | None:
        p = self.inner.poses
        return None if p is None else np.asarray(p)[:self.n]

    @property
    def timestamps(self) -> np.ndarray | None:
        t = self.inner.timestamps
        return None if t is None else np.asarray(t)[:self.n]


def _first(dataset: Dataset[Any], n: int) -> Any:
    if n < 1:
        raise ConfigError(f"--frames must be at least 1, got {n}", key="frames")
    return _First(dataset, n)
