"""A pose graph for a SLAM front end: odometry edges from the caller's poses, loop edges from
verified closures, optimised with GTSAM (Levenberg-Marquardt) under a robust kernel.

Keyframe ``i`` holds the sensor-to-world pose ``T_i``. An odometry edge between consecutive
keyframes is the front end's relative motion ``inv(T_{i-1}) @ T_i``; a loop edge is a
closure's ``relative_pose``, which maps query points into the match frame, i.e. it measures
``inv(T_match) @ T_query``.

A wrong closure must not drag the map apart. The default, ``kernel: gnc``, optimises with
graduated non-convexity (GTSAM's ``GncLMOptimizer``, truncated least squares): it starts from
the convex problem and tightens the loss step by step, so a loop edge whose pose disagrees
with the rest of the graph ends with weight 0, while the odometry edges are known inliers.
A fixed Cauchy or Huber kernel (``kernel: cauchy``/``huber``, ``kernel_width`` sigmas) is the
cheaper alternative; it also down-weights the *true* closures of a trajectory that has drifted
by many sigmas, which is why it is not the default.

Odometry drifts in pitch and roll, and so in height, wherever no loop closes; loop edges only
pin the places that are revisited. ``level_sigma`` adds a weak prior to every keyframe that
its up axis stays near the first keyframe's (GTSAM's ``AttitudeFactorPose3``, yaw free), which
holds for a ground vehicle's sensor to within the road's slope. It is off by default, since a
handheld or aerial sensor tilts freely; ``seqlpd slam`` turns it on.

Whether the prior helps depends on how fast the odometry tilts. It flattens every tilt that
lasts long enough, the road's real hills as well as the drift: worth it for an odometry that
climbs metres between revisits, a loss for one that hardly tilts. The loop edges measure
which it is: each says how far the odometry between its two keyframes tilts away from the
closure, over the square root of the keyframes between them (a random walk's rate). With
``level_min_drift`` set, the prior applies while the median of that rate over the loop edges
so far is at least ``level_min_drift``, and not below it; before the first loop it applies.

A failed registration errs by a metre in one step while the steps around it err by
centimetres, and with the same sigmas on every odometry edge the graph spreads that error over
every step between the nearest loops. ``odometry_deviation`` widens the edge of a step that
departs from the step before it (a constant-velocity guess, as KISS-ICP's), where
registrations fail. It helps an odometry whose error lies in a few such steps and costs one
that drifts a little at every step, so ``deviation_max_drift`` applies it only once the loops
measure the odometry tilting slower than that rate. The odometry edges are kept in both forms,
apart from :attr:`PoseGraph.graph`, so the choice can change as loops arrive.

GTSAM is imported when a graph is built, so ``import seqlpd`` stays light and the class can be
named without the extra installed. Every input is checked before the graph changes: a rejected
pose or closure leaves it exactly as it was.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np
from pydantic import ValidationError

from seqlpd.errors import ConfigError, InputError
from seqlpd.export.common import check_pose
from seqlpd.slam.graph_params import (  # noqa: F401 - seqlpd slam's settings, re-exported
    DEVIATION_MAX_DRIFT,
    LEVEL_MIN_DRIFT,
    LEVEL_SIGMA,
    ODOMETRY_DEVIATION,
    PoseGraphParams,
)

logger = logging.getLogger(__name__)


def _missing_gtsam(exc: ImportError) -> InputError:
    return InputError("the pose graph needs GTSAM: pip install 'seqlpd[slam]' (PyPI gtsam)")


class PoseGraph:
    """Keyframe poses, odometry and loop edges, and the corrected trajectory."""

    def __init__(self, params: PoseGraphParams | None = None, **overrides: Any) -> None:
        try:
            import gtsam
        except ImportError as exc:
            raise _missing_gtsam(exc) from exc
        try:
            self.params = PoseGraphParams.model_validate(
                {**(params or PoseGraphParams()).model_dump(), **overrides})
        except ValidationError as exc:
            raise ConfigError(f"pose graph parameters: {exc}") from exc
        self._gtsam = gtsam
        self.graph = gtsam.NonlinearFactorGraph()
        self.odometry: list[np.ndarray] = []  # the caller's poses, as given
        self.loops: list[tuple[int, int, np.ndarray]] = []
        self._estimate: list[np.ndarray] = []  # corrected poses (odometry-propagated tail)
        self.loop_weights = np.zeros(0)
        """gnc: each loop edge's final weight (1 inlier, 0 rejected), after :meth:`optimize`."""
        p = self.params
        self._odo_noise = gtsam.noiseModel.Diagonal.Sigmas(np.array(
            [p.odometry_rotation_sigma] * 3 + [p.odometry_translation_sigma] * 3))
        base = gtsam.noiseModel.Diagonal.Sigmas(np.array(
            [p.loop_rotation_sigma] * 3 + [p.loop_translation_sigma] * 3))
        self._loop_noise: Any = base
        if p.kernel != "gnc":
            est = gtsam.noiseModel.mEstimator
            kernel = (est.Cauchy if p.kernel == "cauchy" else est.Huber).Create(p.kernel_width)
            self._loop_noise = gtsam.noiseModel.Robust.Create(kernel, base)
        self._known_inliers: list[int] = []  # factor indices in self.graph: the prior
        # the odometry edges, apart from self.graph: with the same sigmas (False) and
        # widened by their step's deviation (True), for odometry_deviation_in_use to choose
        self._odometry_graphs = {False: gtsam.NonlinearFactorGraph(),
                                 True: gtsam.NonlinearFactorGraph()}
        self._odometry_scales: list[float] = []  # per odometry edge: its widened sigmas' factor
        self._up: Any = None  # the world's up, from the first keyframe
        self._loop_factors: list[int] = []
        self._tilt_rates: list[float] = []  # per loop edge: odometry tilt / sqrt(keyframes)
        # the level factors, apart from self.graph so that their sigma can change
        self._level_graph = gtsam.NonlinearFactorGraph()
        self._level_built = p.level_sigma  # the sigma self._level_graph was made with

    def __len__(self) -> int:
        return len(self.odometry)

    @property
    def poses(self) -> np.ndarray:
        """``(N, 4, 4)`` corrected keyframe poses: the last optimisation's, and keyframes
        added since then carried on from it by their odometry."""
        return np.stack(self._estimate) if self._estimate else np.zeros((0, 4, 4))

    @property
    def correction(self) -> float:
        """How far the newest corrected pose lies from the caller's, metres (the drift the
        loop edges have removed so far)."""
        if not self.odometry:
            return 0.0
        return float(np.linalg.norm(self._estimate[-1][:3, 3] - self.odometry[-1][:3, 3]))

    def add_pose(self, pose: np.ndarray) -> int:
        """Append a keyframe at the front end's pose; returns its index."""
        t = check_pose(pose, what=f"pose graph: keyframe {len(self)}")
        g = self._gtsam
        i = len(self)
        if i == 0:
            anchor = g.noiseModel.Isotropic.Sigma(6, 1e-6)  # the first keyframe stays put
            self._known_inliers.append(self.graph.size())
            self.graph.add(g.PriorFactorPose3(0, g.Pose3(t), anchor))
            new = t
        else:
            rel = np.linalg.inv(self.odometry[-1]) @ t
            self._odometry_graphs[False].add(
                g.BetweenFactorPose3(i - 1, i, g.Pose3(rel), self._odo_noise))
            if self.params.odometry_deviation is not None:
                scale = self._odometry_scale(rel)
                self._odometry_scales.append(scale)
                self._odometry_graphs[True].add(
                    g.BetweenFactorPose3(i - 1, i, g.Pose3(rel), self._odometry_noise(scale)))
            new = self._estimate[-1] @ rel
        if self._level_built is not None:
            self._add_level_prior(i, t)
        self.odometry.append(t)
        self._estimate.append(new)
        return i

    def step_deviation(self, rel: np.ndarray) -> float | None:
        """Metres between the step ``rel`` to a new keyframe and the step before it (what a
        constant-velocity model predicts, as KISS-ICP's initial guess does); None before
        the graph holds two keyframes."""
        if len(self) < 2:
            return None
        before = np.linalg.inv(self.odometry[-2]) @ self.odometry[-1]
        return float(np.linalg.norm((np.linalg.inv(before) @ rel)[:3, 3]))

    @property
    def odometry_deviation_in_use(self) -> bool:
        """Whether the next :meth:`optimize` widens the odometry edges of deviating steps:
        ``odometry_deviation`` is set, and, with ``deviation_max_drift``, the loop edges so
        far measure the odometry tilting slower than that (not before the first loop)."""
        p = self.params
        if p.odometry_deviation is None:
            return False
        if p.deviation_max_drift is None:
            return True
        rate = self.odometry_tilt_rate
        return rate is not None and rate < p.deviation_max_drift

    def _odometry_scale(self, rel: np.ndarray) -> float:
        """The factor on the odometry edge's sigmas: ``(deviation / ref) ** 2`` for a step
        that departs from the one before by ``deviation`` metres, more than
        ``ref = odometry_deviation``, else 1. A registration fails mostly where the motion
        changes abruptly; with the same sigma on every edge the graph would spread its error
        over every step between the nearest loops. The square, not the plain ratio: on the
        HDL-64 drive where failures limit the ATE, a scale linear in the deviation left
        most of the error spread (ad hoc, CHANGELOG 2026-12-22)."""
        ref = self.params.odometry_deviation
        deviation = self.step_deviation(rel)
        if ref is None or deviation is None or deviation <= ref:
            return 1.0
        return (deviation / ref) ** 2

    def _odometry_noise(self, scale: float) -> Any:
        """The odometry sigmas times ``scale`` (the fixed model at 1)."""
        if scale == 1.0:
            return self._odo_noise
        p = self.params
        return self._gtsam.noiseModel.Diagonal.Sigmas(scale * np.array(
            [p.odometry_rotation_sigma] * 3 + [p.odometry_translation_sigma] * 3))

    def informations(self) -> tuple[np.ndarray, np.ndarray]:
        """g2o information matrices (translation first) of the odometry edges ``(N-1, 6,
        6)``, as the next :meth:`optimize` weighs them (widened where
        :attr:`odometry_deviation_in_use`), and of a loop edge ``(6, 6)`` before its kernel."""
        p = self.params
        odo = np.array([p.odometry_translation_sigma] * 3 + [p.odometry_rotation_sigma] * 3)
        scales = (np.asarray(self._odometry_scales) if self.odometry_deviation_in_use
                  else np.ones(max(len(self) - 1, 0)))
        odometry = np.zeros((len(scales), 6, 6))
        odometry[:, range(6), range(6)] = (scales[:, None] * odo) ** -2.0
        loop = np.array([p.loop_translation_sigma] * 3 + [p.loop_rotation_sigma] * 3)
        return odometry, np.diag(loop ** -2.0)

    @property
    def odometry_tilt_rate(self) -> float | None:
        """Median over the loop edges of how far the odometry tilts away from the closure,
        radians per square root of the keyframes between the two ends; None before a loop."""
        return float(np.median(self._tilt_rates)) if self._tilt_rates else None

    @property
    def level_sigma_in_use(self) -> float | None:
        """The level prior's sigma the next :meth:`optimize` uses (radians; None: no prior)."""
        p = self.params
        rate = self.odometry_tilt_rate
        if p.level_sigma is None or p.level_min_drift is None or rate is None:
            return p.level_sigma
        return p.level_sigma if rate >= p.level_min_drift else None

    def _add_level_prior(self, i: int, pose: np.ndarray) -> None:
        """Keyframe ``i``'s ``up_axis`` should point where the first keyframe's did:
        odometry drifts in pitch and roll without bound where no loop closes, and a
        vehicle's up stays within a few degrees of gravity. 2-DoF: yaw stays free."""
        g = self._gtsam
        up = np.asarray(self.params.up_axis, np.float64)
        if self._up is None:
            self._up = g.Unit3(pose[:3, :3] @ up)
        noise = g.noiseModel.Isotropic.Sigma(2, self._level_built)
        self._level_graph.add(g.AttitudeFactorPose3(i, self._up, noise, g.Unit3(up)))

    def _tilt(self, rotation: np.ndarray) -> float:
        """Radians between ``up_axis`` and its image under ``rotation``."""
        up = np.asarray(self.params.up_axis, np.float64)
        return float(np.arccos(np.clip(up @ (rotation @ up), -1.0, 1.0)))

    def _level_factors(self) -> Any:
        """The level factors at :attr:`level_sigma_in_use`, remade when it has changed."""
        sigma = self.level_sigma_in_use
        if sigma != self._level_built:
            self._level_built = sigma
            self._level_graph = self._gtsam.NonlinearFactorGraph()
            if sigma is not None:
                for i, t in enumerate(self.odometry):
                    self._add_level_prior(i, t)
        return self._level_graph

    def add_loop(self, query: int, match: int, relative_pose: np.ndarray) -> None:
        """Add a loop edge: ``relative_pose`` maps keyframe ``query``'s points into keyframe
        ``match``'s frame (a verified closure's pose); ``match`` lies before ``query``."""
        n = len(self)
        for name, k in (("query", query), ("match", match)):
            if isinstance(k, bool) or not isinstance(k, (int, np.integer)):
                raise InputError(f"pose graph: loop {name} keyframe must be an integer index, "
                                 f"got {k!r}")
            if not 0 <= int(k) < n:
                raise InputError(f"pose graph: loop {name} keyframe {int(k)} does not exist "
                                 f"(the graph holds keyframes 0..{n - 1})")
        if int(match) >= int(query):
            raise InputError(f"pose graph: loop {query}->{match} points to a keyframe at or "
                             f"after the query; a closure matches an earlier keyframe")
        t = check_pose(relative_pose, what=f"pose graph: loop {query}->{match}")
        g = self._gtsam
        q, m = int(query), int(match)
        self._loop_factors.append(self.graph.size())
        self.graph.add(g.BetweenFactorPose3(m, q, g.Pose3(t), self._loop_noise))
        self.loops.append((q, m, t))
        # the odometry between the two ends against the closure: how fast it tilts
        d = np.linalg.inv(t) @ (np.linalg.inv(self.odometry[m]) @ self.odometry[q])
        self._tilt_rates.append(self._tilt(d[:3, :3]) / np.sqrt(q - m))

    def optimize(self) -> np.ndarray:
        """Optimise from the current estimate; returns the corrected ``(N, 4, 4)`` poses."""
        if not len(self):
            return self.poses
        g = self._gtsam
        initial = g.Values()
        for i, t in enumerate(self._estimate):
            initial.insert(i, g.Pose3(t))
        graph = g.NonlinearFactorGraph(self.graph)
        inliers = list(self._known_inliers)
        for extra in (self._odometry_graphs[self.odometry_deviation_in_use],
                      self._level_factors()):
            inliers += range(graph.size(), graph.size() + extra.size())
            graph.push_back(extra)
        lm = g.LevenbergMarquardtParams()
        lm.setMaxIterations(self.params.max_iterations)
        if self.params.kernel == "gnc" and self.loops:
            gnc = g.GncLMParams(lm)
            gnc.setLossType(g.GncLossType.TLS)
            gnc.setKnownInliers(inliers)
            opt = g.GncLMOptimizer(graph, initial, gnc)
            opt.setInlierCostThresholdsAtProbability(self.params.inlier_probability)
            result = opt.optimize()
            self.loop_weights = np.asarray(opt.getWeights())[self._loop_factors]
        else:
            result = g.LevenbergMarquardtOptimizer(graph, initial, lm).optimize()
        self._estimate = [result.atPose3(i).matrix() for i in range(len(self))]
        logger.debug("pose graph: %d keyframes, %d loops, level sigma %s, error %.4g -> %.4g",
                     len(self), len(self.loops), self._level_built, graph.error(initial),
                     graph.error(result))
        return self.poses

    def write(self, folder: str | Any, timestamps: np.ndarray | None = None) -> dict[str, Any]:
        """Write the corrected and the odometry trajectories (KITTI, and TUM when
        ``timestamps`` are given: what evo reads) and the graph (g2o, with the information
        of :meth:`informations`; every loop edge, as the robust kernel is g2o's to choose)
        into ``folder``; each file is written then renamed. Returns the paths by name."""
        from pathlib import Path

        from seqlpd.export.g2o import write_g2o
        from seqlpd.export.poses import write_kitti_poses, write_tum_poses
        from seqlpd.types import Closure

        out = Path(folder)
        out.mkdir(parents=True, exist_ok=True)
        odo = np.stack(self.odometry) if self.odometry else np.zeros((0, 4, 4))
        paths = {"corrected_kitti": write_kitti_poses(out / "poses_corrected.txt", self.poses),
                 "odometry_kitti": write_kitti_poses(out / "poses_odometry.txt", odo)}
        if timestamps is not None:
            paths["corrected_tum"] = write_tum_poses(out / "poses_corrected.tum", self.poses,
                                                     timestamps)
            paths["odometry_tum"] = write_tum_poses(out / "poses_odometry.tum", odo, timestamps)
        loops = [Closure(q, m, 1.0, True, relative_pose=t) for q, m, t in self.loops]
        odometry_info, loop_info = self.informations()
        paths["graph_g2o"] = write_g2o(out / "pose_graph.g2o", loops, odo,
                                       odometry_information=odometry_info,
                                       loop_information=loop_info)
        return paths
