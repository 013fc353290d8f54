"""Checkpoints of the learned descriptors: architecture, params, config, metrics, weights.

A checkpoint is a plain dict of tensors and built-in types, so it loads with
``torch.load(weights_only=True)``; ``.safetensors`` files hold the same, with the
non-tensor entries as JSON in the metadata. Files are written atomically.
"""

from __future__ import annotations

import inspect
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
from torch import nn

from seqlpd.errors import DataError, did_you_mean
from seqlpd.nn.lpd_light import LPDLight
from seqlpd.nn.pointnetvlad import PointNetVLAD

FORMAT = "seqlpd-checkpoint"
VERSION = 1

#: Architecture name -> (module class, fixed constructor params).
ARCHITECTURES: dict[str, tuple[type[nn.Module], dict[str, Any]]] = {
    "pointnetvlad": (PointNetVLAD, {}),
    "lpd_light": (LPDLight, {"num_features": 4, "cartesian": False}),
    "lpd_net": (LPDLight, {"num_features": 10, "cartesian": True}),
}


def build_model(architecture: str, **params: Any) -> nn.Module:
    """Construct an untrained model of a registered architecture."""
    if architecture not in ARCHITECTURES:
        raise DataError(f"unknown architecture '{architecture}'"
                        f"{did_you_mean(architecture, ARCHITECTURES)}; "
                        f"valid: {', '.join(ARCHITECTURES)}")
    cls, fixed = ARCHITECTURES[architecture]
    return cls(**{**params, **fixed})


def count_parameters(model: nn.Module) -> int:
    """Trainable parameters (BN running statistics are buffers and not counted)."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad)


@dataclass
class Checkpoint:
    """A loaded checkpoint."""

    architecture: str
    arch_params: dict[str, Any]
    state_dict: dict[str, torch.Tensor]
    config: dict[str, Any] = field(default_factory=dict)
    metrics: dict[str, Any] = field(default_factory=dict)
    extra: dict[str, Any] = field(default_factory=dict)
    """Training state for ``--resume`` (optimiser, epoch, RNG), absent in shipped weights."""

    def model(self) -> nn.Module:
        """Build the architecture and load the weights (in float32)."""
        m = build_model(self.architecture, **self.arch_params)
        sd = {k: (v.float() if v.is_floating_point() else v) for k, v in self.state_dict.items()}
        try:
            m.load_state_dict(sd)
        except RuntimeError as exc:
            raise DataError(f"checkpoint weights do not fit architecture '{self.architecture}' "
                            f"with params {self.arch_params}: {str(exc)[:300]}") from exc
        return m


def save_checkpoint(path: str | os.PathLike[str], model: nn.Module, architecture: str,
                    arch_params: dict[str, Any], *, config: dict[str, Any] | None = None,
                    metrics: dict[str, Any] | None = None, extra: dict[str, Any] | None = None,
                    half: bool = False) -> Path:
    """Write ``model`` to ``path`` (``.pt`` or ``.safetensors``); ``half`` stores fp16."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    sd = {k: v.detach().cpu().clone() for k, v in model.state_dict().items()}
    if half:
        sd = {k: (v.half() if v.is_floating_point() else v) for k, v in sd.items()}
    meta = {"format": FORMAT, "version": VERSION, "architecture": architecture,
            "arch_params": dict(arch_params), "config": config or {}, "metrics": metrics or {}}
    tmp = out.with_name(out.name + ".tmp")
    if out.suffix == ".safetensors":
        from safetensors.torch import save_file

        save_file({k: v.contiguous() for k, v in sd.items()}, str(tmp),
                  metadata={"seqlpd": json.dumps(meta)})
    else:
        torch.save({**meta, "state_dict": sd, "extra": extra or {}}, tmp)
    os.replace(tmp, out)
    return out


def load_checkpoint(path: str | os.PathLike[str], *, architecture: str | None = None,
                    output_dim: int | None = None) -> Checkpoint:
    """Load a checkpoint, checking its architecture and descriptor size when given."""
    p = Path(path)
    if not p.is_file():
        raise DataError(f"checkpoint {p} does not exist")
    try:
        if p.suffix == ".safetensors":
            from safetensors import safe_open

            with safe_open(str(p), framework="pt") as f:
                meta = json.loads((f.metadata() or {}).get("seqlpd", "{}"))
                meta["state_dict"] = {k: f.get_tensor(k) for k in f.keys()}  # noqa: SIM118
        else:
            meta = torch.load(p, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch/pickle/safetensors raise many types on corrupt files
        raise DataError(f"checkpoint {p} cannot be read ({type(exc).__name__}: "
                        f"{str(exc)[:200]}); the file may be truncated or not a seqlpd "
                        f"checkpoint") from exc
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise DataError(f"{p} is not a seqlpd checkpoint (no '{FORMAT}' format tag)")
    if meta.get("version", 0) > VERSION:
        raise DataError(f"checkpoint {p} has format version {meta['version']}; this seqlpd "
                        f"reads up to {VERSION}: upgrade seqlpd")
    ck = _checked(meta, p)
    if architecture is not None and ck.architecture != architecture:
        raise DataError(f"checkpoint {p} holds a '{ck.architecture}' model, not "
                        f"'{architecture}'; use the '{ck.architecture}' descriptor or "
                        f"another checkpoint")
    dim = ck.arch_params.get("output_dim", 256)
    if not isinstance(dim, int) or isinstance(dim, bool):
        raise DataError(f"checkpoint {p}: arch_params.output_dim is {dim!r}, not a whole number")
    if output_dim is not None and dim != output_dim:
        raise DataError(f"checkpoint {p} gives {dim}-d descriptors but output_dim={output_dim} "
                        f"was asked; set output_dim: {dim} or use another checkpoint")
    return ck


def _checked(meta: dict[str, Any], p: Path) -> Checkpoint:
    """The entries of a loaded checkpoint dict, each checked; errors name the file and entry."""
    arch = meta.get("architecture")
    if not isinstance(arch, str) or arch not in ARCHITECTURES:
        what = ("has no 'architecture' entry" if arch is None else
                f"has architecture {arch!r}, which this seqlpd does not know"
                f"{did_you_mean(str(arch), ARCHITECTURES)}")
        raise DataError(f"checkpoint {p} {what}; valid: {', '.join(ARCHITECTURES)}")
    sd = meta.get("state_dict")
    if not isinstance(sd, dict) or not all(isinstance(v, torch.Tensor) for v in sd.values()):
        raise DataError(f"checkpoint {p}: 'state_dict' is missing or not a mapping of names to "
                        f"tensors (got {type(sd).__name__})")
    for name, tensor in sd.items():
        if tensor.is_floating_point() and not bool(torch.isfinite(tensor).all()):
            n_bad = int((~torch.isfinite(tensor)).sum())
            raise DataError(f"checkpoint {p}: weight '{name}' holds NaN or inf ({n_bad} of "
                            f"{tensor.numel()} values); the file is corrupt or its training "
                            f"diverged: use another checkpoint")
    parts: dict[str, dict[str, Any]] = {}
    for key in ("arch_params", "config", "metrics", "extra"):
        value = meta.get(key, {})
        if not isinstance(value, dict):
            raise DataError(f"checkpoint {p}: '{key}' is a {type(value).__name__}, expected a "
                            f"mapping")
        parts[key] = dict(value)
    cls, fixed = ARCHITECTURES[arch]
    try:
        inspect.signature(cls).bind(**{**parts["arch_params"], **fixed})
    except TypeError as exc:
        raise DataError(f"checkpoint {p}: arch_params {parts['arch_params']} do not fit "
                        f"architecture '{arch}' ({exc})") from exc
    return Checkpoint(arch, parts["arch_params"], sd, parts["config"], parts["metrics"],
                      parts["extra"])
