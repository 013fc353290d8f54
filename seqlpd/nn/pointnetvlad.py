"""PointNetVLAD (Uy and Lee, CVPR 2018) as in the original TensorFlow model."""

from __future__ import annotations

import itertools

import torch
import torch.nn.functional as F
from torch import nn

from seqlpd.nn.netvlad import NetVLAD
from seqlpd.nn.tnet import TNet


def tf_init(layer: nn.Conv1d | nn.Linear) -> nn.Conv1d | nn.Linear:
    """Glorot-uniform weights and zero biases, as the original TensorFlow layers start.

    PyTorch's default (weights of std 1/sqrt(3 fan_in), random biases) shrinks the signal about
    0.4x per layer while the biases stay, so the 1024-d point features of an untrained network
    are mostly one constant vector: in eval mode all descriptors nearly coincide, while in train
    mode the BatchNorm layers after the VLAD projection blow their differences up, and the
    first training steps wiped out what the untrained network could tell apart."""
    nn.init.xavier_uniform_(layer.weight)
    if layer.bias is not None:
        nn.init.zeros_(layer.bias)
    return layer


def point_convs(channels: list[int], *, bn: bool = False) -> nn.Sequential:
    """Shared per-point 1x1 convs with ReLU (BN optional: the original main convs have none)."""
    layers: list[nn.Module] = []
    for a, b in itertools.pairwise(channels):
        layers.append(nn.Conv1d(a, b, 1))
        if bn:
            layers.append(nn.BatchNorm1d(b))
        layers.append(nn.ReLU(inplace=True))
    return nn.Sequential(*layers)


class PointNetVLAD(nn.Module):
    """3x3 input T-Net, conv 64-64, 64x64 feature T-Net, conv 64-128-1024, NetVLAD-64 to 256.

    About 19.78 M parameters at the defaults, almost all in the 65536 x 256 projection.

    ``feature_transform=False`` keeps the 64x64 feature transform at the identity it starts
    as: the T-Net is still built, so the initialisation and the state dict do not change,
    but it is skipped. Why one would: trained, the transform swings far from the identity
    within the first steps and undoes what the untrained features could tell apart
    (measured in docs/learned.md). LPD-Light's feature T-Net only picks kNN neighbours,
    indices that pass no gradient, so it never trains there.
    """

    architecture = "pointnetvlad"

    def __init__(self, output_dim: int = 256, clusters: int = 64, gating: bool = True,
                 feature_transform: bool = True) -> None:
        super().__init__()
        self.feature_transform = feature_transform
        self.input_tnet = TNet(3)
        self.mlp1 = point_convs([3, 64, 64])
        self.feature_tnet = TNet(64)
        self.mlp2 = point_convs([64, 64, 128, 1024])
        for layer in (*self.mlp1, *self.mlp2):  # no BatchNorm follows them: start as TF does
            if isinstance(layer, nn.Conv1d):
                tf_init(layer)
        self.vlad = NetVLAD(1024, clusters, output_dim, gating)

    def forward(self, points: torch.Tensor) -> torch.Tensor:
        """``(B, N, 3)`` clouds to ``(B, output_dim)`` L2-normalised descriptors."""
        x = points[..., :3].transpose(1, 2)
        x = torch.bmm(self.input_tnet(x).transpose(1, 2), x)
        x = self.mlp1(x)
        if self.feature_transform:
            x = torch.bmm(self.feature_tnet(x).transpose(1, 2), x)
        x = F.normalize(self.mlp2(x).transpose(1, 2), dim=2)   # per point, contiguous
        return F.normalize(self.vlad(x), dim=1)
