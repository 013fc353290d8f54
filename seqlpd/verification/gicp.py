"""Geometric verification with small_gicp's generalised ICP.

The query scan (source) is registered onto the candidate's scan (target). Registration only
converges from a rough start, so it is seeded from the yaw a descriptor estimated, when the
caller gives one, and otherwise from ``headings`` evenly spaced yaws (a road driven the other
way needs a start near 180 degrees; 4 seeds miss real reverse revisits that 12 catch). Every
seed is aligned on coarse voxels; the best is refined at ``downsampling_resolution``.

Acceptance must not be satisfiable by the ground alone: two scans of *different* places
share a ground plane, and the untouched identity transform already puts most of their points
within a metre of each other. So by default (``criterion: structure``) the fitness is the
share of the query's non-ground points (a RANSAC plane removed from both scans) that have a
non-ground match-scan point within ``max_correspondence_distance`` after alignment, and the
candidate is accepted when it reaches ``min_inlier_ratio``. ``criterion: all`` counts every
point, as verifiers that ignore the ground do. How the threshold was chosen:
``benchmarks/verifier_criteria.py`` and docs/benchmarks.md.

**Prepared scans are remembered.** A query is verified against several candidates, and the
map scans of one revisit are candidates of several consecutive queries; each scan's
downsampled clouds, covariances and fitness points are computed once and kept for the
``cache_scans`` most recently used scans (keyed by a digest of the points, so only the same
points reuse them). They are what would be computed again, so the result is the same.

small_gicp is imported on first use; install it with ``pip install seqlpd[registration]``.
"""

from __future__ import annotations

import hashlib
import logging
import threading
from collections import OrderedDict
from typing import Any, Literal

import numpy as np
from pydantic import Field

from seqlpd.core.component import Params
from seqlpd.core.verifier import Verification, Verifier
from seqlpd.errors import InputError, RegistryError

logger = logging.getLogger(__name__)


class GICPParams(Params):
    """Parameters of :class:`GICPVerifier`."""

    downsampling_resolution: float = Field(0.5, gt=0, description="voxel size of the final "
                                           "alignment and of the fitness, metres")
    coarse_resolution: float = Field(2.0, gt=0, description="voxel size at which every seed "
                                     "is aligned, metres")
    coarse_correspondence_distance: float = Field(
        5.0, gt=0, description="inlier distance of the seed alignments (m): two scans of one "
        "place may lie several metres apart")
    max_correspondence_distance: float = Field(1.0, gt=0, description="inlier distance (m)")
    criterion: Literal["structure", "all"] = Field(
        "structure", description="fitness over non-ground points ('structure') or all points")
    min_inlier_ratio: float = Field(0.7, ge=0, le=1, description="accept at this fitness")
    headings: int = Field(12, ge=1, description="seed yaws tried when no yaw is given")
    coarse_iterations: int = Field(10, ge=1, description="iterations of each seed's "
                                   "alignment (it only has to reach the right basin)")
    max_iterations: int = Field(30, ge=1, description="iterations of the refinements")
    num_neighbors: int = Field(10, ge=3, description="neighbours for the covariances")
    num_threads: int = Field(1, ge=1)
    min_points: int = Field(50, ge=3, description="fewer (non-ground) points after "
                            "downsampling: reject")
    ground_threshold: float = Field(0.25, gt=0, description="points this close to the RANSAC "
                                    "ground plane are ground, metres")
    cache_scans: int = Field(16, ge=0, description="scans whose prepared clouds are kept "
                             "for the next verifications (0: none)")


def yaw_matrix(yaw: float) -> np.ndarray:
    """4x4 rotation about z by ``yaw`` radians."""
    c, s = np.cos(yaw), np.sin(yaw)
    t = np.eye(4)
    t[:2, :2] = [[c, -s], [s, c]]
    return t


def _small_gicp() -> Any:
    try:
        import small_gicp
    except ImportError as exc:
        raise RegistryError("verifier 'gicp' needs small_gicp: pip install small-gicp "
                            "(or pip install seqlpd[registration])") from exc
    return small_gicp


class GICPVerifier(Verifier[GICPParams]):
    """Accept a candidate when GICP aligns the two scans' structure with enough inliers."""

    name = "gicp"
    summary = "small_gicp GICP from multi-heading seeds; accepts on non-ground inlier ratio"

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        self._lock = threading.Lock()
        self._scans: OrderedDict[bytes, _Scan] = OrderedDict()  # least recently used first

    def __getstate__(self) -> dict[str, Any]:
        # a copy sent to another process starts with no remembered scans (locks don't pickle)
        return {"params": self.params}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.params = state["params"]
        self._lock = threading.Lock()
        self._scans = OrderedDict()

    def seeds(self, initial_yaw: float | None) -> list[float]:
        """Yaws to start from: the given one, else ``headings`` evenly spaced ones."""
        if initial_yaw is not None:
            if not np.isfinite(initial_yaw):
                raise InputError(f"gicp: initial_yaw must be finite, got {initial_yaw}")
            return [float(initial_yaw)]
        n = self.params.headings
        return [2 * np.pi * i / n for i in range(n)]

    def verify(self, query_points: np.ndarray, match_points: np.ndarray,
               initial_yaw: float | None = None) -> Verification:
        """Register the query onto the match; the pose maps query points into the match frame."""
        p = self.params
        seeds = self.seeds(initial_yaw)
        q, m = self._scan(query_points, "query"), self._scan(match_points, "match")
        q_fit, m_fit = q.get("fit", self._fitness_points), m.get("fit", self._fitness_points)
        if min(len(q_fit), len(m_fit)) < p.min_points:
            logger.info("gicp: rejected, %d/%d points to judge the fit by (< %d)", len(q_fit),
                        len(m_fit), p.min_points)
            return Verification(False, None, 0.0)
        tree = m.get("tree", self._fitness_tree)
        coarse_q, coarse_m = self._prepared(q, p.coarse_resolution), \
            self._prepared(m, p.coarse_resolution)
        best, best_fit = None, -1.0
        for yaw in seeds:
            pose = self._align(coarse_q, coarse_m, yaw_matrix(yaw),
                               p.coarse_correspondence_distance, p.coarse_iterations)
            fit = self._fitness(pose, q_fit, tree)
            if fit > best_fit:
                best, best_fit = pose, fit
        assert best is not None
        # a middle step, so the fine alignment starts inside its own correspondence distance
        mid = 0.5 * (p.coarse_resolution + p.downsampling_resolution)
        pose = self._align(self._prepared(q, mid), self._prepared(m, mid), best,
                           2.0 * p.max_correspondence_distance, p.max_iterations)
        pose = self._align(self._prepared(q, p.downsampling_resolution),
                           self._prepared(m, p.downsampling_resolution), pose,
                           p.max_correspondence_distance, p.max_iterations)
        fit = self._fitness(pose, q_fit, tree)
        if not np.isfinite(pose).all():
            return Verification(False, None, 0.0)
        return Verification(fit >= p.min_inlier_ratio, pose, fit)

    def _scan(self, points: np.ndarray, who: str) -> _Scan:
        """The scan's remembered preparations (new ones for points not seen lately)."""
        xyz = _xyz(points, who)
        key = hashlib.blake2b(xyz.data, digest_size=16).digest()
        with self._lock:
            scan = self._scans.get(key)
            if scan is None:
                scan = self._scans[key] = _Scan(xyz)
            self._scans.move_to_end(key)
            while len(self._scans) > self.params.cache_scans:
                self._scans.popitem(last=False)
        return scan

    def _prepared(self, scan: _Scan, resolution: float) -> tuple[Any, Any]:
        return scan.get(("gicp", resolution), lambda xyz: self._prepare(xyz, resolution))

    def _fitness_tree(self, xyz: np.ndarray) -> Any:
        from scipy.spatial import cKDTree

        return cKDTree(self._fitness_points(xyz))

    def _fitness_points(self, xyz: np.ndarray) -> np.ndarray:
        from seqlpd.data.submaps import remove_ground, voxel_downsample

        p = self.params
        pts = remove_ground(xyz, threshold=p.ground_threshold) if p.criterion == "structure" \
            else xyz
        return voxel_downsample(pts, p.downsampling_resolution).astype(np.float64)

    def _fitness(self, pose: np.ndarray, pts: np.ndarray, tree: Any) -> float:
        moved = pts @ pose[:3, :3].T + pose[:3, 3]
        d, _ = tree.query(moved, k=1, distance_upper_bound=self.params.max_correspondence_distance)
        return float(np.isfinite(d).mean())

    def _prepare(self, xyz: np.ndarray, resolution: float) -> tuple[Any, Any]:
        p = self.params
        return _small_gicp().preprocess_points(xyz, downsampling_resolution=resolution,
                                               num_neighbors=p.num_neighbors,
                                               num_threads=p.num_threads)

    def _align(self, source: tuple[Any, Any], target: tuple[Any, Any], init: np.ndarray,
               max_distance: float, iterations: int) -> np.ndarray:
        res = _small_gicp().align(target[0], source[0], target[1], init_T_target_source=init,
                                  registration_type="GICP",
                                  max_correspondence_distance=max_distance,
                                  num_threads=self.params.num_threads,
                                  max_iterations=iterations)
        return np.asarray(res.T_target_source, dtype=np.float64)


class _Scan:
    """One scan's points and what has been computed from them, each thing once."""

    def __init__(self, xyz: np.ndarray) -> None:
        self.xyz = xyz
        self._made: dict[Any, Any] = {}
        self._lock = threading.Lock()

    def get(self, what: Any, make: Any) -> Any:
        """``make(xyz)``, computed on the first call for ``what`` only."""
        with self._lock:
            if what not in self._made:
                self._made[what] = make(self.xyz)
            return self._made[what]


def _xyz(points: np.ndarray, who: str) -> np.ndarray:
    arr = np.asarray(points)
    if arr.ndim != 2 or arr.shape[1] < 3:
        raise InputError(f"gicp: {who} scan has shape {arr.shape}; expected (N, 3) or (N, 4)")
    xyz = arr[:, :3].astype(np.float64)
    finite = np.isfinite(xyz).all(axis=1)
    if not finite.all():
        logger.warning("gicp: dropped %d non-finite points of the %s scan",
                       int((~finite).sum()), who)
        xyz = xyz[finite]
    return xyz
