"""The training loop: tuples, loss, Adam with step decay, validation, checkpoints, resume."""

from __future__ import annotations

import json
import logging
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from seqlpd.data.groundtruth import training_tuples
from seqlpd.descriptors.learned import network_input
from seqlpd.errors import ConfigError, DataError
from seqlpd.eval.place_recognition import evaluate_recall, sets_from_positions
from seqlpd.nn.checkpoint import build_model, load_checkpoint, save_checkpoint
from seqlpd.training.config import AugmentConfig, DataConfig, TrainConfig
from seqlpd.training.data import PlaceSet, sim_places, toy_places
from seqlpd.training.losses import lazy_quadruplet_loss, lazy_triplet_loss
from seqlpd.training.tuples import TupleSampler

logger = logging.getLogger(__name__)

FEATURES = {"pointnetvlad": (), "lpd_light": ("dz", "vz", "s2d", "l2d"),
            "lpd_net": ("curvature_change", "omnivariance", "linearity", "eigen_entropy",
                        "density", "verticality", "dz", "vz", "s2d", "l2d")}


@dataclass
class TrainResult:
    """What a run produced."""

    history: list[dict[str, float]] = field(default_factory=list)
    untrained: dict[str, float] = field(default_factory=dict)
    last: Path | None = None
    best: Path | None = None
    stopped_early: bool = False


def learning_rate(cfg: TrainConfig, epoch: int) -> float:
    """``lr * decay^(epoch // decay_every)``, floored at ``min_lr``."""
    o = cfg.optim
    return max(o.lr * o.decay ** (epoch // o.decay_every), o.min_lr)


def pick_device(want: str) -> torch.device:
    """``cuda`` if asked (error if absent) or if ``auto`` finds one, else ``cpu``."""
    if want == "cuda" and not torch.cuda.is_available():
        raise ConfigError("device 'cuda' asked but torch sees no GPU; use cpu or auto",
                          key="device")
    return torch.device("cuda" if want != "cpu" and torch.cuda.is_available() else "cpu")


def load_places(d: DataConfig, seeds: list[int], *, training: bool = False) -> PlaceSet:
    """Build the places of ``seeds`` (and, for ``training``, of ``d.train_trajectories``)
    from the configured source."""
    if d.source == "toy":
        if d.unit != "submap" or d.train_trajectories:
            raise ConfigError("the toy source makes submaps of its own worlds only; "
                              "data.unit 'scan' and data.train_trajectories need source: sim",
                              key="data.source")
        return toy_places(seeds, runs=d.runs, places=d.places, num_points=d.num_points)
    trajectories = ([(t.seed, t.trajectory, t.sensors) for t in d.train_trajectories]
                    if training else [])
    return sim_places(seeds, runs=d.runs, frames=d.frames, num_points=d.num_points,
                      route=d.route, sensors=d.sensors, stride=d.stride, unit=d.unit,
                      trajectories=trajectories)


def initial_weights(cfg: TrainConfig) -> dict[str, torch.Tensor]:
    """The state dict ``cfg.init_weights`` names, checked against the configured model."""
    from seqlpd.descriptors.learned import resolve_weights

    assert cfg.init_weights is not None
    path = resolve_weights(cfg.init_weights, cfg.architecture)
    ck = load_checkpoint(path, architecture=cfg.architecture)
    if ck.arch_params != dict(cfg.model):
        raise ConfigError(f"{path} was trained with model {ck.arch_params}, this run "
                          f"configures {dict(cfg.model)}; make them equal",
                          key="init_weights")
    return ck.model().state_dict()


def network_inputs(places: PlaceSet, architecture: str, canonical: bool = False) -> np.ndarray:
    """``(M, N, 3 + F)`` float32 inputs, built once per cloud exactly as a descriptor loading
    the checkpoint builds them (:func:`seqlpd.descriptors.learned.network_input`)."""
    return np.stack([network_input(c, FEATURES[architecture], canonical=canonical)
                     for c in places.clouds])


@torch.no_grad()
def embed(model: nn.Module, inputs: np.ndarray, device: torch.device,
          batch: int = 16) -> np.ndarray:
    """Descriptors of all inputs with the model in eval mode."""
    was = model.training
    model.eval()
    out = [model(torch.from_numpy(inputs[s:s + batch]).to(device)).cpu().numpy()
           for s in range(0, len(inputs), batch)]
    model.train(was)
    return np.concatenate(out)


def recall_on(places: PlaceSet, desc: np.ndarray, radius: float = 25.0) -> dict[str, float]:
    """PointNetVLAD-protocol Recall@1 / @1% with run r of every world as run r, true within
    ``radius`` metres."""
    runs = [np.flatnonzero(places.run == r) for r in np.unique(places.run)]
    sets = sets_from_positions([places.positions[r] for r in runs],
                               [places.positions[r] for r in runs], radius=radius,
                               name="validation")
    res = evaluate_recall(sets, [desc[r] for r in runs], [desc[r] for r in runs])
    return {"recall@1": res.recall_at_1, "recall@1%": res.recall_1pct}


def train(cfg: TrainConfig, *, resume: bool = False,
          config_dict: dict[str, Any] | None = None) -> TrainResult:
    """Run (or resume) training as configured; checkpoints go to ``cfg.out``."""
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(cfg.threads or os.cpu_count() or 1)
    torch.manual_seed(cfg.seed)
    device = pick_device(cfg.device)
    arch_params = dict(cfg.model)
    model = build_model(cfg.architecture, **arch_params).to(device)
    opt = torch.optim.Adam(model.parameters(), lr=cfg.optim.lr)
    result, start = TrainResult(), 0
    last = out / "last.pt"
    if cfg.init_weights is not None and not resume:
        model.load_state_dict(initial_weights(cfg))
        logger.info("starting from the weights %s", cfg.init_weights)
    if resume:
        ck = load_checkpoint(last, architecture=cfg.architecture)
        model.load_state_dict(ck.state_dict)
        opt.load_state_dict(ck.extra["optimizer"])
        start = int(ck.extra["epoch"]) + 1
        result.history = list(ck.metrics.get("history", []))
        result.untrained = dict(ck.metrics.get("untrained", {}))
        torch.set_rng_state(ck.extra["torch_rng"])
        logger.info("resumed %s at epoch %d", last, start)

    t0 = time.perf_counter()
    train_set = load_places(cfg.data, cfg.data.train_seeds, training=True)
    train_in = network_inputs(train_set, cfg.architecture, cfg.data.canonical_yaw)
    val_set = val_in = None
    if cfg.validate_every:
        val_set = load_places(cfg.data, cfg.data.val_seeds)
        val_in = network_inputs(val_set, cfg.architecture, cfg.data.canonical_yaw)
    logger.info("data: %d training and %d validation places in %.1f s", len(train_set),
                0 if val_set is None else len(val_set), time.perf_counter() - t0)
    tuples = training_tuples(train_set.positions, cfg.data.positive_radius,
                             cfg.data.negative_radius)
    sampler = TupleSampler(tuples, cfg.positives, cfg.negatives, cfg.hard_negatives,
                           seed=cfg.seed + start)
    if val_set is not None and val_in is not None and not result.untrained:
        result.untrained = recall_on(val_set, embed(model, val_in, device),
                                     cfg.data.val_radius)
        logger.info("untrained: %s", result.untrained)

    best = max((h.get("recall@1", -1.0) for h in result.history), default=-1.0)
    steps = cfg.steps_per_epoch or int(np.ceil(sampler.queries.size / cfg.queries_per_step))
    t_train = time.perf_counter()
    for epoch in range(start, cfg.epochs):
        t_epoch = time.perf_counter()
        lr = learning_rate(cfg, epoch)
        for g in opt.param_groups:
            g["lr"] = lr
        if cfg.hard_negatives:
            sampler.set_embeddings(embed(model, train_in, device))
        train_mode(model, cfg.freeze_bn)
        losses = _run_epoch(cfg, model, opt, sampler, train_in, device, steps, epoch)
        row: dict[str, float] = {"epoch": epoch, "lr": lr, "loss": float(np.mean(losses)),
                                 "steps": steps,
                                 "step_s": (time.perf_counter() - t_epoch) / steps}
        if val_set is not None and val_in is not None and (epoch + 1) % cfg.validate_every == 0:
            row.update(recall_on(val_set, embed(model, val_in, device), cfg.data.val_radius))
        result.history.append(row)
        logger.info("epoch %d: %s", epoch, row)
        metrics = {"history": result.history, "untrained": result.untrained}
        extra = {"optimizer": opt.state_dict(), "epoch": epoch, "torch_rng": torch.get_rng_state()}
        result.last = save_checkpoint(last, model, cfg.architecture, arch_params,
                                      config=config_dict or cfg.model_dump(), metrics=metrics,
                                      extra=extra)
        if row.get("recall@1", -1.0) > best:
            best = row["recall@1"]
            result.best = save_checkpoint(out / "best.pt", model, cfg.architecture, arch_params,
                                          config=config_dict or cfg.model_dump(),
                                          metrics={**metrics, "best_epoch": epoch})
        spent = time.perf_counter() - t_train
        if cfg.time_limit_s is not None and spent > cfg.time_limit_s and epoch + 1 < cfg.epochs:
            logger.warning("time limit %.0f s reached after epoch %d (%.0f s); stopping early",
                           cfg.time_limit_s, epoch, spent)
            result.stopped_early = True
            break
    (out / "metrics.json").write_text(json.dumps({"history": result.history,
                                                  "untrained": result.untrained,
                                                  "stopped_early": result.stopped_early},
                                                 indent=2))
    return result


def train_mode(model: nn.Module, freeze_bn: bool) -> None:
    """Training mode; with ``freeze_bn`` the BatchNorm layers stay on their running
    statistics (their affine parameters still learn)."""
    model.train()
    if freeze_bn:
        for m in model.modules():
            if isinstance(m, nn.modules.batchnorm._BatchNorm):
                m.eval()


def augment(x: torch.Tensor, aug: AugmentConfig) -> torch.Tensor:
    """``x`` ``(B, N, C)`` with each cloud's xyz turned about z and jittered as configured.

    Randomness comes from torch's generator, so a seeded run repeats exactly.
    """
    if aug.yaw <= 0.0 and aug.jitter <= 0.0:
        return x
    xyz = x[..., :3]
    if aug.yaw > 0.0:
        a = (torch.rand(x.shape[0], device=x.device) * 2.0 - 1.0) * np.radians(aug.yaw)
        c, s = torch.cos(a), torch.sin(a)
        xy = xyz[..., :2]
        rot = torch.stack([c[:, None] * xy[..., 0] - s[:, None] * xy[..., 1],
                           s[:, None] * xy[..., 0] + c[:, None] * xy[..., 1]], dim=-1)
        xyz = torch.cat([rot, xyz[..., 2:3]], dim=-1)
    if aug.jitter > 0.0:
        xyz = xyz + torch.randn_like(xyz) * aug.jitter
    return torch.cat([xyz, x[..., 3:]], dim=-1)


def _run_epoch(cfg: TrainConfig, model: nn.Module, opt: torch.optim.Optimizer,
               sampler: TupleSampler, inputs: np.ndarray, device: torch.device, steps: int,
               epoch: int) -> list[float]:
    from tqdm import tqdm

    order = sampler.rng.permutation(sampler.queries)
    losses: list[float] = []
    bar = tqdm(range(steps), desc=f"epoch {epoch}", disable=not cfg.progress, leave=False)
    for step in bar:
        qs = [order[(step * cfg.queries_per_step + j) % order.size]
              for j in range(cfg.queries_per_step)]
        tup = [sampler.sample(int(q)) for q in qs]
        idx = np.concatenate([np.r_[t.query, t.positives, t.negatives, t.other] for t in tup])
        x = augment(torch.from_numpy(inputs[idx]).to(device), cfg.augment)
        d = model(x).view(len(tup), 1 + cfg.positives + cfg.negatives + 1, -1)
        q, pos = d[:, 0], d[:, 1:1 + cfg.positives]
        neg, other = d[:, 1 + cfg.positives:-1], d[:, -1]
        if cfg.loss.kind == "quadruplet":
            loss = lazy_quadruplet_loss(q, pos, neg, other, cfg.loss.margin1, cfg.loss.margin2,
                                        cfg.loss.positive)
        else:
            loss = lazy_triplet_loss(q, pos, neg, cfg.loss.margin1, cfg.loss.positive)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        if not torch.isfinite(loss):
            raise DataError(f"loss became {loss.item()} at epoch {epoch} step {step}; lower "
                            f"optim.lr")
        losses.append(float(loss.item()))
        bar.set_postfix(loss=f"{np.mean(losses[-20:]):.3f}")
    return losses
