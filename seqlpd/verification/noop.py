"""The no-op verifier: accepts every candidate without a pose (the paper's behaviour)."""

from __future__ import annotations

import numpy as np

from seqlpd.core.component import Params
from seqlpd.core.verifier import Verification, Verifier


class NoVerification(Verifier[Params]):
    """Accept every candidate; no relative pose is estimated."""

    name = "none"

    def verify(self, query_points: np.ndarray, match_points: np.ndarray,
               initial_yaw: float | None = None) -> Verification:
        """Accept, with fitness 1 and no pose."""
        return Verification(True, None, 1.0)
