"""The PointNet T-Net: predicts a ``k x k`` transform of its input points or features."""

from __future__ import annotations

import torch
from torch import nn


class TNet(nn.Module):
    """PointNetVLAD's transform net: conv 64-128-1024 with BN, max-pool, fc 512-256 with BN.

    A final linear layer maps to ``k*k`` values; it starts at zero weights and an identity
    bias, so an untrained T-Net leaves its input unchanged.
    """

    def __init__(self, k: int, in_channels: int | None = None) -> None:
        super().__init__()
        self.k = k
        c = in_channels or k
        layers: list[nn.Module] = []
        for a, b in ((c, 64), (64, 128), (128, 1024)):
            layers += [nn.Conv1d(a, b, 1), nn.BatchNorm1d(b), nn.ReLU(inplace=True)]
        self.convs = nn.Sequential(*layers)
        self.fcs = nn.Sequential(nn.Linear(1024, 512), nn.BatchNorm1d(512), nn.ReLU(inplace=True),
                                 nn.Linear(512, 256), nn.BatchNorm1d(256), nn.ReLU(inplace=True))
        self.out = nn.Linear(256, k * k)
        nn.init.zeros_(self.out.weight)
        with torch.no_grad():
            self.out.bias.copy_(torch.eye(k).flatten())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Map ``(B, C, N)`` to the ``(B, k, k)`` transform (applied as ``x^T @ T``)."""
        h = self.convs(x).amax(dim=2)
        return self.out(self.fcs(h)).view(-1, self.k, self.k)
