"""PointNetVLAD's lazy triplet and lazy quadruplet losses on squared L2 distances."""

from __future__ import annotations

from typing import Literal

import torch

Positive = Literal["closest", "farthest"]


def _sq(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Squared L2 between ``(B, D)`` and ``(B, M, D)``: ``(B, M)``."""
    return ((b - a.unsqueeze(1)) ** 2).sum(dim=2)


def _positive_distance(q: torch.Tensor, pos: torch.Tensor, which: Positive) -> torch.Tensor:
    d = _sq(q, pos)
    return d.min(dim=1).values if which == "closest" else d.max(dim=1).values


def lazy_triplet_loss(q: torch.Tensor, pos: torch.Tensor, neg: torch.Tensor,
                      margin: float = 0.5, positive: Positive = "closest") -> torch.Tensor:
    """``max_j [m + d(q, p) - d(q, n_j)]_+``, averaged over the batch.

    ``q`` is ``(B, D)``, ``pos`` ``(B, P, D)``, ``neg`` ``(B, Nn, D)``; ``p`` is the closest
    positive (PointNetVLAD's choice) or the farthest.
    """
    dp = _positive_distance(q, pos, positive)
    return (margin + dp.unsqueeze(1) - _sq(q, neg)).clamp_min(0).max(dim=1).values.mean()


def lazy_quadruplet_loss(q: torch.Tensor, pos: torch.Tensor, neg: torch.Tensor,
                         other: torch.Tensor, margin1: float = 0.5, margin2: float = 0.2,
                         positive: Positive = "closest") -> torch.Tensor:
    """Lazy triplet plus ``max_j [m2 + d(q, p) - d(o, n_j)]_+`` with ``o`` the other negative.

    ``other`` is ``(B, D)``: a cloud that is neither a positive of the query nor of any
    chosen negative, so the second term pushes negatives apart from unrelated places too.
    """
    dp = _positive_distance(q, pos, positive)
    trip = (margin1 + dp.unsqueeze(1) - _sq(q, neg)).clamp_min(0).max(dim=1).values
    second = (margin2 + dp.unsqueeze(1) - _sq(other, neg)).clamp_min(0).max(dim=1).values
    return (trip + second).mean()
