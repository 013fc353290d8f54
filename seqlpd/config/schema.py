"""The schema of a pipeline config. Unknown keys are rejected at every depth."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import ConfigDict, Field, model_validator

from seqlpd.core.component import NoBoolNumbers, Params


class _Strict(NoBoolNumbers):
    model_config = ConfigDict(extra="forbid")


class ComponentBlock(_Strict):
    """A component chosen by registry name, with its own parameters."""

    type: str
    params: dict[str, Any] = Field(default_factory=dict)


class SearchConfig(_Strict):
    """How a query reaches its candidates: through the clusters, its nearest neighbours, or
    against everything."""

    mode: Literal["coarse_to_fine", "nearest", "exhaustive"] = "coarse_to_fine"
    top_clusters: int = Field(1, ge=1, description="clusters searched by the fine step")
    top_k: int = Field(50, ge=1, description="nearest: entries proposed per query")
    spread: int = Field(2, ge=0, description="nearest: rows added on either side of each "
                        "proposed entry, for sequence matchers")


class EvaluationConfig(_Strict):
    """Loop-closure ground truth from poses."""

    radius: float = Field(4.0, gt=0, description="metres in the ground plane")
    min_gap_frames: int = Field(50, ge=0)
    min_gap_seconds: float | None = Field(None, ge=0)
    pose_translation_m: float = Field(1.0, gt=0, description="a verified closure's pose is "
                                      "right within this translation of the ground truth's")
    pose_rotation_deg: float = Field(2.0, gt=0, description="... and within this rotation")


class OnlineParams(Params):
    """Settings of the online ``LoopDetector`` (the config's ``online`` block, or keyword
    arguments). The ``exclude_*`` settings are the recent-frame rule of both modes: an
    offline run applies them too, so the two agree on which frames a query may match."""

    threshold: float | None = Field(None, allow_inf_nan=False,
                                    description="accept a match whose score reaches this (a "
                                    "finite number); None = every best match goes to the "
                                    "verifier")
    exclude_recent: int | None = Field(None, ge=0, description="newest frames a query may not "
                                       "match; None = the matcher's own exclude_recent")
    exclude_seconds: float | None = Field(None, ge=0, description="also exclude frames newer "
                                          "than this many seconds (needs timestamps)")
    exclude_metres: float | None = Field(None, ge=0, description="also exclude frames fewer "
                                         "than this many metres of travel back (needs poses)")
    min_points: int = Field(100, ge=1, description="frames with fewer points are skipped")
    top_clusters: int | None = Field(None, ge=1, description="clusters searched; None = the "
                                     "config's search.top_clusters (3 from components)")
    min_cluster_frames: int = Field(100, ge=2, description="first clustering at this map size")
    recluster_every: int = Field(500, ge=1, description="full re-clustering every N new frames")
    recluster: Literal["background", "sync", "manual"] = "background"
    recluster_delay: int = Field(50, ge=1, description="background re-clustering takes "
                                 "effect this many frames after its snapshot, waiting there "
                                 "if unfinished, so closures never depend on thread timing")
    keep_points: int = Field(8192, ge=0, description="points kept per frame for verification "
                             "(voxel centroids, evenly strided); 0 keeps none")
    keep_voxel: float = Field(0.3, ge=0, description="voxel size (m) of the kept points; 0 "
                              "strides the raw scan")
    verify_top: int = Field(1, ge=1, description="best candidates tried by the verifier")


class RuntimeConfig(_Strict):
    """Execution settings that do not change results."""

    batch_size: int = Field(16, ge=1)
    progress: bool = True
    plots: bool = True


class PipelineConfig(_Strict):
    """A whole pipeline: data, descriptor, clusterer, matcher, search and evaluation."""

    name: str = Field("pipeline", pattern=r"^[A-Za-z0-9_.-]*[A-Za-z0-9_-][A-Za-z0-9_.-]*$",
                      description="the run's folder under --out: letters, digits, _ . - "
                      "(not only dots)")
    dataset: ComponentBlock | None = None
    descriptor: ComponentBlock
    clusterer: ComponentBlock | None = None
    matcher: ComponentBlock
    verifier: ComponentBlock | None = None
    search: SearchConfig = Field(default_factory=lambda: SearchConfig())
    evaluation: EvaluationConfig = Field(default_factory=lambda: EvaluationConfig())
    runtime: RuntimeConfig = Field(default_factory=lambda: RuntimeConfig())
    online: OnlineParams = Field(default_factory=lambda: OnlineParams(),
                                 description="settings of the online LoopDetector")

    @model_validator(mode="after")
    def _coarse_needs_clusters(self) -> PipelineConfig:
        if self.search.mode == "coarse_to_fine" and self.clusterer is None:
            raise ValueError("search.mode 'coarse_to_fine' needs a 'clusterer' block; "
                             "add one or set search.mode: exhaustive")
        return self


#: top-level key -> component kind of the block stored there
COMPONENT_KEYS: dict[str, str] = {
    "dataset": "dataset",
    "descriptor": "descriptor",
    "clusterer": "clusterer",
    "matcher": "matcher",
    "verifier": "verifier",
}
