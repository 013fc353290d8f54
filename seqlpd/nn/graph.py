"""kNN graphs and edge convolution for LPD-Net's graph-based aggregation.

The feature-space kNN compares every point with every other (O(N^2)); it runs in chunks of
query points so that the distance block never exceeds ``max_block`` elements.
"""

from __future__ import annotations

from typing import cast

import torch
from torch import nn

#: Elements in one chunk of the pairwise-distance matrix (4 M floats = 16 MB): small blocks
#: stay in cache and are faster than one big matrix, besides bounding the memory.
DEFAULT_MAX_BLOCK = 1 << 22


def knn_indices(x: torch.Tensor, k: int, *, max_block: int = DEFAULT_MAX_BLOCK) -> torch.Tensor:
    """Indices ``(B, N, k)`` of each point's k nearest neighbours (itself included).

    ``x`` is ``(B, C, N)``; distances are squared L2 in the C-dimensional feature space.
    """
    b, _, n = x.shape
    if n < k:
        raise ValueError(f"kNN graph with k={k} needs at least {k} points, got {n}")
    chunk = max(1, min(n, max_block // max(1, b * n)))
    with torch.no_grad():
        xt = x.detach().transpose(1, 2)                     # (B, N, C)
        sq = (xt * xt).sum(dim=2)                           # (B, N)
        out = []
        for s in range(0, n, chunk):
            q = xt[:, s:s + chunk]
            # ||q||^2 is constant per row, so it does not change the ranking.
            d = torch.baddbmm(sq[:, None, :], q, xt.transpose(1, 2), alpha=-2.0)
            out.append(d.topk(k, dim=2, largest=False).indices)
        return torch.cat(out, dim=1)


def gather_neighbours(x: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """Gather ``(B, C, N)`` features at ``(B, N, k)`` indices into ``(B, C, N, k)``."""
    b, c, n = x.shape
    k = idx.shape[2]
    flat = (idx + torch.arange(b, device=x.device).view(b, 1, 1) * n).reshape(-1)
    g = x.transpose(1, 2).reshape(b * n, c)[flat]
    return g.view(b, n, k, c).permute(0, 3, 1, 2)


class EdgeConv(nn.Module):
    """Edge features ``[x_i, x_j - x_i]``, two conv + BN + ReLU, then max over neighbours.

    The first conv is linear in ``[x_i, x_j - x_i]``, so it is computed per point and only
    its neighbour term is gathered: the same result as convolving the stacked edge tensor,
    with ``k`` times fewer multiplications in that layer.
    """

    def __init__(self, in_channels: int, out_channels: int = 64) -> None:
        super().__init__()
        self.in_channels = in_channels
        self.conv1 = nn.Conv2d(2 * in_channels, out_channels, 1)
        self.bn1 = nn.BatchNorm2d(out_channels)
        self.conv2 = nn.Conv2d(out_channels, out_channels, 1)
        self.bn2 = nn.BatchNorm2d(out_channels)
        self.act = nn.ReLU(inplace=True)

    def forward(self, x: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
        """``(B, C, N)`` features and ``(B, N, k)`` neighbours to ``(B, out, N)``."""
        w = self.conv1.weight[:, :, 0, 0]
        wa, wb = w[:, :self.in_channels], w[:, self.in_channels:]
        bias = cast(torch.Tensor, self.conv1.bias)
        centre = torch.einsum("oc,bcn->bon", wa - wb, x) + bias.view(1, -1, 1)
        nbr = gather_neighbours(torch.einsum("oc,bcn->bon", wb, x), idx)
        h = self.act(self.bn1(centre.unsqueeze(3) + nbr))
        h = self.act(self.bn2(self.conv2(h)))
        return h.amax(dim=3)
