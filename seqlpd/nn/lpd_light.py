"""LPD-Light (SeqLPD's variant of LPD-Net) and, with the Cartesian branch, full LPD-Net."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from seqlpd.nn.graph import DEFAULT_MAX_BLOCK, EdgeConv, knn_indices
from seqlpd.nn.netvlad import NetVLAD
from seqlpd.nn.pointnetvlad import point_convs
from seqlpd.nn.tnet import TNet


class LPDLight(nn.Module):
    """xyz + local features -> T-Net, conv 64-64, feature T-Net, graph aggregation, NetVLAD.

    The kNN graph (``k`` neighbours) is built on the *transformed* 64-d features; the edge
    features come from the features *before* the transform. With ``cartesian=True`` a second
    edge branch uses the xyz neighbourhood too (LPD-Net's parallel structure) and both are
    concatenated. Input: ``(B, N, 3 + num_features)``.
    """

    architecture = "lpd_light"

    def __init__(self, num_features: int = 4, output_dim: int = 256, clusters: int = 64,
                 k: int = 20, cartesian: bool = False, gating: bool = True,
                 max_block: int = DEFAULT_MAX_BLOCK) -> None:
        super().__init__()
        self.num_features, self.k, self.cartesian, self.max_block = (num_features, k, cartesian,
                                                                     max_block)
        self.input_tnet = TNet(3)
        self.mlp1 = point_convs([3 + num_features, 64, 64], bn=True)
        self.feature_tnet = TNet(64)
        self.edge_feature = EdgeConv(64, 64)
        self.edge_xyz = EdgeConv(64, 64) if cartesian else None
        self.head = point_convs([128 if cartesian else 64, 64, 128, 1024], bn=True)
        self.vlad = NetVLAD(1024, clusters, output_dim, gating)

    def forward(self, points: torch.Tensor) -> torch.Tensor:
        """``(B, N, 3+F)`` to ``(B, output_dim)`` L2-normalised descriptors."""
        if points.shape[-1] != 3 + self.num_features:
            raise ValueError(f"LPD-Light expects {3 + self.num_features} input channels "
                             f"(xyz + {self.num_features} features), got {points.shape[-1]}")
        xyz = points[..., :3].transpose(1, 2)
        xyz_t = torch.bmm(self.input_tnet(xyz).transpose(1, 2), xyz)
        f = self.mlp1(torch.cat([xyz_t, points[..., 3:].transpose(1, 2)], dim=1))
        g = torch.bmm(self.feature_tnet(f).transpose(1, 2), f)
        h = self.edge_feature(f, knn_indices(g, self.k, max_block=self.max_block))
        if self.edge_xyz is not None:
            h_xyz = self.edge_xyz(f, knn_indices(xyz, self.k, max_block=self.max_block))
            h = torch.cat([h, h_xyz], dim=1)
        x = F.normalize(self.head(h).transpose(1, 2), dim=2)
        return F.normalize(self.vlad(x), dim=1)
