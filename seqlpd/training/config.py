"""The training configuration (``seqlpd train CONFIG``), validated with pydantic."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Literal

from pydantic import ConfigDict, Field, ValidationError, field_validator

from seqlpd.core.component import NoBoolNumbers
from seqlpd.errors import ConfigError

Sensor = Literal["vlp16", "hdl64"]


def _vlp16_only() -> list[Sensor]:
    return ["vlp16"]


class _Strict(NoBoolNumbers):
    model_config = ConfigDict(extra="forbid", frozen=True)


class TrajectoryDrive(_Strict):
    """A simulated drive along a KITTI trajectory (a poses file), in a world of ``seed``."""

    seed: int
    trajectory: str = Field(description="KITTI poses file, e.g. "
                            "../shared/data/kitti_poses/05.txt")
    sensors: list[Sensor] | None = Field(None, min_length=1, description="the LiDARs "
                                         "that drive it (default: data.sensors)")


class DataConfig(_Strict):
    """Where the places come from; train and validation worlds must not share seeds."""

    source: Literal["toy", "sim"] = "toy"
    train_seeds: list[int] = Field(default_factory=lambda: [0, 1, 2, 3])
    val_seeds: list[int] = Field(default_factory=lambda: [1000, 1001])
    runs: int = Field(2, ge=2)
    places: int = Field(40, ge=4, description="toy: submaps per run")
    frames: int = Field(300, ge=0, description="sim: scans per drive (0: the whole route, "
                        "for the demo route)")
    route: Literal["procedural", "demo"] = Field("procedural", description="sim: the route; "
                                                 "'demo' loops back in both directions")
    train_trajectories: list[TrajectoryDrive] = Field(
        default_factory=list, description="sim: more training drives, along KITTI "
        "trajectories (validation stays on val_seeds)")
    sensors: list[Sensor] = Field(
        default_factory=_vlp16_only, min_length=1, description="sim: each world "
        "(training and validation) is driven once with each of these LiDARs; the drives of "
        "one world share its places, so the same place seen by two sensors is a positive")
    unit: Literal["submap", "scan"] = Field("submap", description="sim: a place is a 20 m "
                                            "PointNetVLAD submap, or one raw scan prepared "
                                            "as the pipeline prepares it (ground removed, "
                                            "resampled to num_points)")
    stride: float = Field(10.0, gt=0, description="sim: metres between places")
    num_points: int = Field(4096, ge=32)
    canonical_yaw: bool = Field(False, description="turn every cloud to its canonical "
                                "heading (seqlpd.data.submaps.canonical_yaw) before the "
                                "network; a descriptor loading the checkpoint does the same")
    positive_radius: float = Field(10.0, gt=0, description="metres: training positives "
                                   "lie within this of the query")
    negative_radius: float = Field(50.0, gt=0, description="metres: training negatives lie "
                                   "beyond this")
    val_radius: float = Field(25.0, gt=0, description="metres: a validation retrieval is "
                              "true within this (PointNetVLAD's 25; the loop-closure "
                              "protocol's 4 picks the epoch at the scale the pipeline is "
                              "judged on)")

    @field_validator("sensors")
    @classmethod
    def _distinct(cls, sensors: list[str]) -> list[str]:
        if len(set(sensors)) != len(sensors):
            raise ValueError(f"each sensor once: {sensors} would drive a world twice with the "
                             f"same LiDAR")
        return sensors


class LossConfig(_Strict):
    """Lazy quadruplet (default) or lazy triplet loss."""

    kind: Literal["quadruplet", "triplet"] = "quadruplet"
    margin1: float = 0.5
    margin2: float = 0.2
    positive: Literal["closest", "farthest"] = "closest"


class OptimConfig(_Strict):
    """Adam with ``lr * decay^(epoch // decay_every)``, floored at ``min_lr``."""

    lr: float = 5e-5
    decay: float = 0.9
    decay_every: int = Field(5, ge=1)
    min_lr: float = 1e-5


class AugmentConfig(_Strict):
    """Random changes to each training cloud at every step (xyz only; the local features
    LPD-Light appends are invariant to yaw and are left as computed)."""

    yaw: float = Field(0.0, ge=0.0, le=180.0, description="rotate about z by a uniform angle "
                       "in [-yaw, yaw] degrees (180: any heading, for reverse revisits)")
    jitter: float = Field(0.0, ge=0.0, description="std of Gaussian noise added to xyz, in "
                          "the normalised submap's units")


class TrainConfig(_Strict):
    """Everything one training run needs."""

    architecture: Literal["pointnetvlad", "lpd_light", "lpd_net"] = "lpd_light"
    model: dict[str, Any] = Field(default_factory=lambda: {"output_dim": 256})
    data: DataConfig = Field(default_factory=DataConfig)
    loss: LossConfig = Field(default_factory=LossConfig)
    optim: OptimConfig = Field(default_factory=OptimConfig)
    augment: AugmentConfig = Field(default_factory=AugmentConfig)
    positives: int = Field(2, ge=1)
    negatives: int = Field(18, ge=1)
    hard_negatives: int = Field(0, ge=0, description="of the negatives, mined from cached "
                                "embeddings refreshed every epoch")
    init_weights: str | None = Field(None, description="start from these weights instead "
                                     "of a random network: a shipped name (seqlpd/assets/"
                                     "weights/manifest.json) or a checkpoint path")
    queries_per_step: int = Field(1, ge=1)
    freeze_bn: bool = Field(False, description="keep every BatchNorm layer on its running "
                            "statistics while training (only its scale and shift learn): "
                            "for small tuples, whose batch statistics are noisy")
    epochs: int = Field(20, ge=1)
    steps_per_epoch: int | None = Field(None, ge=1, description="default: every query once")
    time_limit_s: float | None = Field(None, gt=0, description="stop after the epoch in "
                                       "which this much training wall time has passed")
    seed: int = 0
    device: Literal["auto", "cpu", "cuda"] = "auto"
    threads: int | None = Field(None, ge=1)
    validate_every: int = Field(1, ge=0, description="epochs between validations; 0: never")
    out: str = "runs/train"
    progress: bool = True


def load_train_config(path: str | os.PathLike[str],
                      overrides: dict[str, Any] | None = None) -> TrainConfig:
    """Read and validate a YAML training config; errors name the file and key."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError("training config does not exist", file=str(p))
    from seqlpd.config.loader import load_yaml_file

    raw = load_yaml_file(p)
    if raw is None or raw == {}:
        raise ConfigError("the training config is empty; a run needs at least its "
                          "'architecture' and 'data' (see configs/train/)", file=str(p))
    if not isinstance(raw, dict):
        raise ConfigError(f"expected a mapping at the top level, got {type(raw).__name__}",
                          file=str(p))
    raw.update(overrides or {})
    return parse_train_config(raw, file=str(p))


def parse_train_config(raw: dict[str, Any], file: str | None = None) -> TrainConfig:
    """Validate a config mapping."""
    try:
        cfg = TrainConfig(**raw)
    except ValidationError as exc:
        err = exc.errors()[0]
        key = ".".join(str(x) for x in err["loc"])
        raise ConfigError(f"{err['msg']} (got {err.get('input')!r})", file=file, key=key) from exc
    overlap = set(cfg.data.train_seeds) & set(cfg.data.val_seeds)
    if overlap:
        raise ConfigError(f"validation worlds must be held out, but seeds {sorted(overlap)} "
                          f"are also training seeds", file=file, key="data.val_seeds")
    return cfg
