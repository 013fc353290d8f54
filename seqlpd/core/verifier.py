"""The verifier interface: geometric check of a candidate closure, giving a relative pose."""

from __future__ import annotations

from abc import abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from seqlpd.core.component import Component, P


@dataclass(frozen=True)
class Verification:
    """Outcome of registering a query scan against a candidate's scan."""

    accepted: bool
    relative_pose: np.ndarray | None
    fitness: float


class Verifier(Component[P]):
    """Accepts or rejects a candidate by registration of the two scans."""

    kind: ClassVar[str] = "verifier"

    @abstractmethod
    def verify(self, query_points: np.ndarray, match_points: np.ndarray,
               initial_yaw: float | None = None) -> Verification:
        """Register ``query_points`` onto ``match_points`` and decide."""
