"""Inference-time folding of BatchNorm layers into the layer they follow.

In eval mode a BatchNorm is a fixed per-channel scale and shift, so it can be folded into the
weights of the convolution or linear layer before it; the network then computes the same
function (up to float rounding, about 1e-7 on a descriptor) with fewer passes over its
activations. Folding removed about a seventh of LPD-Light's time per 512-point cloud here
(one thread, ad hoc). Training never sees a folded network: only a descriptor's inference
model is folded.
"""

from __future__ import annotations

import torch
from torch import nn
from torch.nn.utils.fusion import fuse_conv_bn_eval, fuse_linear_bn_eval

from seqlpd.errors import InputError
from seqlpd.nn.graph import EdgeConv

_NORMS = (nn.BatchNorm1d, nn.BatchNorm2d)


def fold_batchnorm(model: nn.Module) -> nn.Module:
    """Fold, in place, every BatchNorm that directly follows a convolution or linear layer in
    an ``nn.Sequential``, and those of :class:`~seqlpd.nn.graph.EdgeConv`; returns ``model``.

    The model must be in eval mode (a training-mode BatchNorm normalises by the batch).
    """
    if model.training:
        raise InputError("fold_batchnorm needs a model in eval mode; call model.eval() first")
    _fold(model)
    return model


def _fold(module: nn.Module) -> None:
    for name, child in module.named_children():
        if isinstance(child, nn.Sequential):
            setattr(module, name, _folded_sequence(child))
        elif isinstance(child, EdgeConv):
            _fold_edgeconv(child)
        else:
            _fold(child)


def _folded_sequence(seq: nn.Sequential) -> nn.Sequential:
    items, i = list(seq), 0
    out: list[nn.Module] = []
    while i < len(items):
        layer = items[i]
        norm = items[i + 1] if i + 1 < len(items) else None
        if isinstance(norm, _NORMS) and norm.track_running_stats:
            if isinstance(layer, nn.Linear):
                out.append(fuse_linear_bn_eval(layer, norm))
                i += 2
                continue
            if isinstance(layer, (nn.Conv1d, nn.Conv2d)):
                out.append(fuse_conv_bn_eval(layer, norm))
                i += 2
                continue
        _fold(layer)
        out.append(layer)
        i += 1
    return nn.Sequential(*out)


def _fold_edgeconv(edge: EdgeConv) -> None:
    """EdgeConv applies ``bn1`` to its first convolution's output (computed from that
    convolution's weight and bias, split per point) and ``bn2`` after ``conv2``."""
    bn1, bn2 = edge.bn1, edge.bn2
    if not (isinstance(bn1, nn.BatchNorm2d) and isinstance(bn2, nn.BatchNorm2d)):
        return  # folded already
    with torch.no_grad():
        scale, shift = _affine(bn1)
        edge.conv1.weight.mul_(scale.view(-1, 1, 1, 1))
        bias = edge.conv1.bias
        assert bias is not None
        bias.mul_(scale).add_(shift)
    edge.bn1 = nn.Identity()
    edge.conv2 = fuse_conv_bn_eval(edge.conv2, bn2)
    edge.bn2 = nn.Identity()


def _affine(norm: nn.BatchNorm2d) -> tuple[torch.Tensor, torch.Tensor]:
    """``(scale, shift)`` with ``norm(y) == y * scale + shift`` per channel in eval mode."""
    var, mean = norm.running_var, norm.running_mean
    assert var is not None and mean is not None
    scale = torch.rsqrt(var + norm.eps)
    if norm.weight is not None:
        scale = scale * norm.weight
    shift = -mean * scale
    if norm.bias is not None:
        shift = shift + norm.bias
    return scale, shift
