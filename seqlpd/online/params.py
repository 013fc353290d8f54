"""The closure type the online detector returns, and its counters.

The detector's settings, :class:`~seqlpd.config.schema.OnlineParams`, live in the config
schema with the rest of a pipeline's settings.
"""

from __future__ import annotations

from dataclasses import dataclass

from seqlpd.types import Closure


@dataclass(frozen=True)
class OnlineClosure(Closure):
    """A closure from the online detector. ``fitness`` is the verifier's (None: unverified).

    ``query`` and ``match`` are stream frame numbers: the count of ``add`` /
    ``add_descriptor`` calls before that frame, skipped frames included.
    """

    fitness: float | None = None


@dataclass
class DetectorStats:
    """Counters of what the detector did with its input."""

    frames: int = 0
    inserted: int = 0
    skipped_few_points: int = 0
    dropped_nonfinite_points: int = 0
    candidates_rejected_score: int = 0
    candidates_rejected_verification: int = 0
    closures: int = 0
