"""``seqlpd train CONFIG`` and ``seqlpd info NAME`` (learned-model sizes)."""

from __future__ import annotations

import json
from pathlib import Path

import typer


def train_cmd(
    config: Path = typer.Argument(..., help="training YAML (see configs/train/)"),
    resume: bool = typer.Option(False, "--resume", help="continue from OUT/last.pt"),
    device: str | None = typer.Option(None, "--device", help="auto, cpu or cuda"),
    out: str | None = typer.Option(None, "--out", help="override the output folder"),
    epochs: int | None = typer.Option(None, "--epochs", help="override the epoch count"),
) -> None:
    """Train a learned descriptor; checkpoints and metrics.json go to the config's ``out``."""
    from seqlpd.training.config import load_train_config
    from seqlpd.training.trainer import train

    overrides = {k: v for k, v in (("device", device), ("out", out), ("epochs", epochs))
                 if v is not None}
    cfg = load_train_config(config, overrides)
    res = train(cfg, resume=resume)
    typer.echo(json.dumps({"untrained": res.untrained, "history": res.history,
                           "last": str(res.last), "best": str(res.best)}, indent=2))


def info_cmd(name: str = typer.Argument(..., help="pointnetvlad, lpd_light or lpd_net")) -> None:
    """Print a learned architecture's parameter count and layer groups."""
    from seqlpd.nn.checkpoint import build_model, count_parameters

    model = build_model(name)
    groups = {n: count_parameters(m) for n, m in model.named_children()}
    typer.echo(json.dumps({"architecture": name, "parameters": count_parameters(model),
                           "by_module": groups}, indent=2))


def register(app: typer.Typer) -> None:
    """Add ``train`` and ``info``."""
    app.command("train")(train_cmd)
    app.command("info")(info_cmd)
