"""NetVLAD aggregation with a 256-d projection and context gating (PointNetVLAD's loupe)."""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn


class ContextGating(nn.Module):
    """``x * sigmoid(BN(x W))``: learnt feature re-weighting (Miech et al.)."""

    def __init__(self, dim: int) -> None:
        super().__init__()
        self.fc = nn.Linear(dim, dim, bias=False)
        self.bn = nn.BatchNorm1d(dim)
        nn.init.normal_(self.fc.weight, std=1.0 / math.sqrt(dim))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Gate ``(B, dim)``."""
        return x * torch.sigmoid(self.bn(self.fc(x)))


class NetVLAD(nn.Module):
    """Soft-assignment VLAD over per-point features, then FC + BN (+ gating) to ``output_dim``.

    Assignments go through BN (no cluster biases), residuals are intra-normalised per
    cluster and the whole vector L2-normalised before the ``D*K -> output_dim`` layer.
    """

    def __init__(self, feature_dim: int = 1024, clusters: int = 64, output_dim: int = 256,
                 gating: bool = True) -> None:
        super().__init__()
        self.feature_dim, self.clusters, self.output_dim = feature_dim, clusters, output_dim
        std = 1.0 / math.sqrt(feature_dim)
        self.cluster_weights = nn.Parameter(torch.randn(feature_dim, clusters) * std)
        self.cluster_weights2 = nn.Parameter(torch.randn(1, feature_dim, clusters) * std)
        self.assign_bn = nn.BatchNorm1d(clusters)
        self.hidden = nn.Parameter(torch.randn(feature_dim * clusters, output_dim)
                                   / math.sqrt(clusters))
        self.out_bn = nn.BatchNorm1d(output_dim)
        self.gating = ContextGating(output_dim) if gating else None

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Aggregate ``(B, N, D)`` per-point features into ``(B, output_dim)`` (not normalised)."""
        b, n, d = x.shape
        act = x.reshape(b * n, d) @ self.cluster_weights
        act = F.softmax(self.assign_bn(act), dim=1).view(b, n, self.clusters)
        # Residuals are laid out (B, K, D) so the intra-normalisation runs over contiguous
        # memory; the flattened order (k*D + d) is therefore not TF's (d*K + k).
        a = act.sum(dim=1).unsqueeze(2) * self.cluster_weights2[0].t()      # (B, K, D)
        vlad = torch.bmm(act.transpose(1, 2), x) - a                         # (B, K, D)
        vlad = F.normalize(vlad, dim=2)
        vlad = F.normalize(vlad.reshape(b, d * self.clusters), dim=1)
        out = self.out_bn(vlad @ self.hidden)
        return self.gating(out) if self.gating is not None else out
