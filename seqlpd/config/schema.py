"""The schema of a pipeline config. Unknown keys are rejected at every depth."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from seqlpd.online.params import OnlineParams


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class ComponentBlock(_Strict):
    """A component chosen by registry name, with its own parameters."""

    type: str
    params: dict[str, Any] = Field(default_factory=dict)


class SearchConfig(_Strict):
    """How a query reaches its candidates: through the clusters, or against everything."""

    mode: Literal["coarse_to_fine", "exhaustive"] = "coarse_to_fine"
    top_clusters: int = Field(1, ge=1, description="clusters searched by the fine step")


class EvaluationConfig(_Strict):
    """Loop-closure ground truth from poses."""

    radius: float = Field(4.0, gt=0, description="metres in the ground plane")
    min_gap_frames: int = Field(50, ge=0)
    min_gap_seconds: float | None = Field(None, ge=0)


class RuntimeConfig(_Strict):
    """Execution settings that do not change results."""

    batch_size: int = Field(16, ge=1)
    progress: bool = True
    plots: bool = True


class PipelineConfig(_Strict):
    """A whole pipeline: data, descriptor, clusterer, matcher, search and evaluation."""

    name: str = Field("pipeline", pattern=r"^[A-Za-z0-9_.-]+$")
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
