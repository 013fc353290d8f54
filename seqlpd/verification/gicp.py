"""Geometric verification with small_gicp's generalised ICP.

The query scan (source) is registered onto the candidate's scan (target). Registration only
converges from a rough start, so it is seeded from the yaw a descriptor estimated, when the
caller gives one, and otherwise from ``headings`` evenly spaced yaws: a road driven the other
way needs a start near 180 degrees. The seed with the highest inlier ratio wins, and the
candidate is accepted when that ratio reaches ``min_inlier_ratio``. The inlier ratio (source
points with a target correspondence within ``max_correspondence_distance`` after alignment)
is the reported fitness, in [0, 1].

small_gicp is imported on first use; install it with ``pip install seqlpd[registration]``.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np
from pydantic import Field

from seqlpd.core.component import Params
from seqlpd.core.verifier import Verification, Verifier
from seqlpd.errors import InputError, RegistryError

logger = logging.getLogger(__name__)


class GICPParams(Params):
    """Parameters of :class:`GICPVerifier`."""

    downsampling_resolution: float = Field(0.5, gt=0, description="voxel size in metres")
    max_correspondence_distance: float = Field(1.0, gt=0, description="inlier distance (m)")
    min_inlier_ratio: float = Field(0.5, ge=0, le=1, description="accept at this fitness")
    headings: int = Field(4, ge=1, description="seed yaws tried when no yaw is given")
    max_iterations: int = Field(30, ge=1)
    num_neighbors: int = Field(10, ge=3, description="neighbours for the covariances")
    num_threads: int = Field(1, ge=1)
    min_points: int = Field(50, ge=3, description="fewer points after downsampling: reject")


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
    """Accept a candidate when GICP aligns the two scans with enough inliers."""

    name = "gicp"
    summary = "small_gicp GICP registration, multi-heading seeds, inlier-ratio acceptance"

    def seeds(self, initial_yaw: float | None) -> list[float]:
        """Yaws to start from: the given one, else ``headings`` evenly spaced ones."""
        if initial_yaw is not None:
            if not np.isfinite(initial_yaw):
                raise InputError(f"gicp: initial_yaw must be finite, got {initial_yaw}")
            return [float(initial_yaw)]
        n = self.params.headings
        return [2 * np.pi * i / n for i in range(n)]

    def _prepare(self, points: np.ndarray, who: str) -> tuple[Any, Any]:
        arr = np.asarray(points)
        if arr.ndim != 2 or arr.shape[1] < 3:
            raise InputError(f"gicp: {who} scan has shape {arr.shape}; expected (N, 3) or (N, 4)")
        xyz = arr[:, :3].astype(np.float64)
        finite = np.isfinite(xyz).all(axis=1)
        if not finite.all():
            logger.warning("gicp: dropped %d non-finite points of the %s scan",
                           int((~finite).sum()), who)
            xyz = xyz[finite]
        p = self.params
        return _small_gicp().preprocess_points(
            xyz, downsampling_resolution=p.downsampling_resolution,
            num_neighbors=p.num_neighbors, num_threads=p.num_threads)

    def verify(self, query_points: np.ndarray, match_points: np.ndarray,
               initial_yaw: float | None = None) -> Verification:
        """Register the query onto the match; the pose maps query points into the match frame."""
        p = self.params
        sg = _small_gicp()
        source, _ = self._prepare(query_points, "query")
        target, tree = self._prepare(match_points, "match")
        n_src = int(source.size())
        if n_src < p.min_points or int(target.size()) < p.min_points:
            logger.info("gicp: rejected, %d/%d points after downsampling (< %d)", n_src,
                        int(target.size()), p.min_points)
            return Verification(False, None, 0.0)
        best_ratio, best_pose = -1.0, None
        for yaw in self.seeds(initial_yaw):
            res = sg.align(target, source, tree, init_T_target_source=yaw_matrix(yaw),
                           registration_type="GICP",
                           max_correspondence_distance=p.max_correspondence_distance,
                           num_threads=p.num_threads, max_iterations=p.max_iterations)
            ratio = float(res.num_inliers) / n_src
            if ratio > best_ratio:
                best_ratio, best_pose = ratio, np.asarray(res.T_target_source, dtype=np.float64)
        accepted = best_ratio >= p.min_inlier_ratio
        return Verification(accepted, best_pose, max(best_ratio, 0.0))
