"""Settings of the online detector, and the closure type it returns."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from pydantic import Field

from seqlpd.core.component import Params
from seqlpd.types import Closure


class OnlineParams(Params):
    """Settings of :class:`~seqlpd.online.detector.LoopDetector` (keyword arguments)."""

    threshold: float | None = Field(None, description="accept a match whose score reaches "
                                    "this; None = every best match goes to the verifier")
    exclude_recent: int | None = Field(None, ge=0, description="newest frames a query may not "
                                       "match; None = the matcher's own exclude_recent")
    exclude_seconds: float | None = Field(None, ge=0, description="also exclude frames newer "
                                          "than this many seconds (needs timestamps)")
    min_points: int = Field(100, ge=1, description="frames with fewer points are skipped")
    top_clusters: int | None = Field(None, ge=1, description="clusters searched; None = the "
                                     "config's search.top_clusters (3 from components)")
    min_cluster_frames: int = Field(100, ge=2, description="first clustering at this map size")
    recluster_every: int = Field(500, ge=1, description="full re-clustering every N new frames")
    recluster: Literal["background", "sync", "manual"] = "background"
    keep_points: int = Field(8192, ge=0, description="points kept per frame for verification "
                             "(evenly strided); 0 keeps none")
    verify_top: int = Field(1, ge=1, description="best candidates tried by the verifier")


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
