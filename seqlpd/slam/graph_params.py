"""The pose graph's noise model and ``seqlpd slam``'s settings of it
(:class:`PoseGraphParams`); :mod:`seqlpd.slam.pose_graph` explains what each part is for."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

#: ``seqlpd slam``'s ``level_sigma``, radians, chosen on the tuning drives kitti05:11 and
#: kitti08:21 (docs/slam.md), where odometry alone drifts in height by metres.
LEVEL_SIGMA = 0.05
#: ``seqlpd slam``'s ``level_min_drift``, radians per square root of a keyframe: between the
#: odometry tilt rates at the loops of the tuning drives, 0.0845 and 0.155 degrees with the
#: VLP-16 (where the prior helps) and 0.0070 with the HDL-64 (where it hurts), at their
#: geometric middle (``benchmarks/graph_noise.py --drive kitti05:11:3 --drive
#: kitti08:21:3 --drive kitti05:11:3:hdl64``, docs/slam.md)
LEVEL_MIN_DRIFT = 0.0004
#: ``seqlpd slam``'s ``odometry_deviation``, metres: the lowest ATE on the HDL-64 tuning
#: drives kitti05:11:3:hdl64 and kitti08:21:3:hdl64, where the gate below lets it apply
#: (``benchmarks/graph_noise.py``, docs/slam.md)
ODOMETRY_DEVIATION = 0.25
#: ``seqlpd slam``'s ``deviation_max_drift``: the same rate as ``LEVEL_MIN_DRIFT``. On the
#: tuning drives the widened edges helped the HDL-64 odometry, which tilts slower than it,
#: and cost the VLP-16 one, which tilts faster (docs/slam.md)
DEVIATION_MAX_DRIFT = LEVEL_MIN_DRIFT


class PoseGraphParams(BaseModel):
    """Noise and kernel of the pose graph (sigmas: radians for rotation, metres for
    translation)."""

    model_config = ConfigDict(extra="forbid")

    odometry_rotation_sigma: float = Field(0.005, gt=0, description="per keyframe, radians")
    odometry_translation_sigma: float = Field(0.1, gt=0, description="per keyframe, metres")
    loop_rotation_sigma: float = Field(0.02, gt=0, description="radians")
    loop_translation_sigma: float = Field(0.2, gt=0, description="metres")
    kernel: Literal["gnc", "cauchy", "huber"] = "gnc"
    kernel_width: float = Field(1.0, gt=0, description="cauchy/huber: in sigmas (whitened "
                                "residual)")
    inlier_probability: float = Field(0.99, gt=0, lt=1, description="gnc: a loop edge whose "
                                      "chi-square residual is below this quantile is an "
                                      "inlier")
    max_iterations: int = Field(100, ge=1)
    level_sigma: float | None = Field(
        None, gt=0, description="radians: each keyframe's up axis (its z) stays within about "
        "this of the first keyframe's, as a ground vehicle's does (a weak gravity prior); "
        "None: no such prior, for sensors that tilt freely")
    level_min_drift: float | None = Field(
        None, gt=0, description="radians per square root of a keyframe: the level prior "
        "applies only while the odometry tilt rate the loop edges measure is at least this "
        "(before the first loop it applies). None: whatever the rate")
    odometry_deviation: float | None = Field(
        None, gt=0, description="metres: an odometry edge whose step departs from the step "
        "before it (a constant-velocity prediction) by more than this gets its sigmas "
        "multiplied by the square of the departure over this, so that a failed "
        "registration's error stays at its edge; meant for keyframes at a steady rate. "
        "None: every edge the same")
    deviation_max_drift: float | None = Field(
        None, gt=0, description="radians per square root of a keyframe: odometry_deviation "
        "applies only once the loop edges measure the odometry tilting slower than this: an "
        "odometry that drifts fast spreads its error over every step, and widened edges "
        "would draw the loops' correction to themselves. None: whatever the rate")
    up_axis: tuple[float, float, float] = Field(
        (0.0, 0.0, 1.0), description="level_sigma: the world's up direction in the sensor "
        "frame, constant on a vehicle (its z axis for a level mount)")

    @field_validator("up_axis")
    @classmethod
    def _unit(cls, v: tuple[float, float, float]) -> tuple[float, float, float]:
        norm = float(np.linalg.norm(v))
        if not np.isfinite(norm) or norm < 1e-9:
            raise ValueError(f"up_axis must be a finite non-zero vector, got {v}")
        return (v[0] / norm, v[1] / norm, v[2] / norm)
