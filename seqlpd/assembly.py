"""The assembly layer: a validated pipeline config in, the components it names out, once.

Every mode of seqlpd runs on an :class:`Assembly`: the offline :class:`~seqlpd.Pipeline`,
the online :class:`~seqlpd.LoopDetector` (from a config, from components, or rebuilt from a
saved map's blocks) and the ablation stages. This module is the only place that turns a
config block into a component, and it decides, once, the two rules the modes must share:

* the search policy: whether queries go through clusters (``search.mode`` with a clusterer)
  and how many clusters they search;
* the recent-frame policy (:class:`~seqlpd.core.recent.RecentPolicy`): the config's
  ``online.exclude_recent`` when set, else the matcher's own ``exclude_recent``, plus
  ``online.exclude_seconds`` and ``online.exclude_metres``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from seqlpd.config.loader import load_config
from seqlpd.config.schema import ComponentBlock, OnlineParams, PipelineConfig
from seqlpd.core.clusterer import Clusterer
from seqlpd.core.component import Component, validate_schema
from seqlpd.core.dataset import Dataset
from seqlpd.core.descriptor import DescriptorExtractor
from seqlpd.core.matcher import Matcher
from seqlpd.core.recent import RecentPolicy
from seqlpd.core.verifier import Verifier
from seqlpd.errors import ConfigError, DataError

#: Clusters searched when a detector is built from components and nothing says otherwise.
DEFAULT_TOP_CLUSTERS = 3

ConfigSource = str | os.PathLike[str] | dict[str, Any] | PipelineConfig
VerifierSpec = str | dict[str, Any] | ComponentBlock | Verifier[Any] | None


@dataclass(frozen=True)
class SearchPolicy:
    """How a query reaches its candidates: through ``top_clusters`` clusters, through its
    ``top_k`` nearest entries (``nearest``, each widened by ``spread`` rows), or all."""

    coarse_to_fine: bool
    top_clusters: int
    nearest: bool = False
    top_k: int = 50
    spread: int = 2


@dataclass
class Assembly:
    """The built components of one pipeline and the rules decided for it.

    ``clusterer`` is None when the search is exhaustive; ``verifier`` is None when there is
    none (or it is the no-op ``none``). ``config`` / ``resolved`` are the validated config and
    its plain mapping, None when the assembly was made from components.
    """

    name: str
    descriptor: DescriptorExtractor[Any]
    matcher: Matcher[Any]
    clusterer: Clusterer[Any] | None
    verifier: Verifier[Any] | None
    search: SearchPolicy
    recent: RecentPolicy
    online: OnlineParams
    config: PipelineConfig | None = None
    resolved: dict[str, Any] | None = None

    def open_dataset(self, data: str | os.PathLike[str] | None = None) -> Dataset[Any]:
        """The dataset at ``data`` (reader guessed from the path), else the config's block."""
        if data is not None:
            from seqlpd.data.open import open_dataset

            return open_dataset(data)
        if self.config is None or self.config.dataset is None:
            raise ConfigError("no dataset: add a 'dataset' block to the config or pass --data",
                              key="dataset")
        dataset: Dataset[Any] = build_block("dataset", self.config.dataset)
        return dataset

    def blocks(self) -> dict[str, dict[str, Any] | None]:
        """The components as config blocks (what a saved map records to rebuild them)."""
        return {"descriptor": component_block(self.descriptor),
                "matcher": component_block(self.matcher),
                "clusterer": component_block(self.clusterer),
                "verifier": component_block(self.verifier)}


def build_block(kind: str, block: ComponentBlock | dict[str, Any]) -> Any:
    """Construct the ``kind`` component a config block names, with validated params."""
    from seqlpd.plugins.registry import build

    b = block if isinstance(block, ComponentBlock) else ComponentBlock.model_validate(block)
    return build(kind, b.type, **b.params)


def component_block(component: Component[Any] | None) -> dict[str, Any] | None:
    """``{type, params}`` of a component (what a config block would say), or None."""
    if component is None:
        return None
    return {"type": component.name, "params": component.params.model_dump(mode="json")}


def search_policy(cfg: PipelineConfig) -> SearchPolicy:
    """The search a config asks for (the schema guarantees a clusterer for coarse-to-fine)."""
    coarse = cfg.search.mode == "coarse_to_fine" and cfg.clusterer is not None
    return SearchPolicy(coarse, cfg.search.top_clusters, cfg.search.mode == "nearest",
                        cfg.search.top_k, cfg.search.spread)


def recent_policy(matcher: Matcher[Any], online: OnlineParams) -> RecentPolicy:
    """The one recent-frame rule: ``online.exclude_recent`` replaces the matcher's own."""
    frames = matcher.exclude_recent if online.exclude_recent is None else online.exclude_recent
    return RecentPolicy(frames=frames, seconds=online.exclude_seconds,
                        metres=online.exclude_metres)


def online_settings(base: dict[str, Any], overrides: dict[str, Any]) -> OnlineParams:
    """Validate online settings: ``overrides`` (keyword arguments) win over ``base``."""
    params = validate_schema(OnlineParams, {**base, **overrides}, what="the online detector",
                             prefix="online")
    assert isinstance(params, OnlineParams)
    return params


def assemble(source: ConfigSource, *, verifier: VerifierSpec = None,
             resolved: dict[str, Any] | None = None, **online: Any) -> Assembly:
    """Build everything a config names. ``verifier`` (a name, a block or an instance)
    replaces the config's; ``online`` keywords override the config's ``online`` block.
    ``resolved`` is the mapping to record with results for a ``PipelineConfig`` source
    (default: its dump)."""
    cfg, dumped = load_config(source)
    resolved = dumped if resolved is None else resolved
    search = search_policy(cfg)
    settings = online_settings(cfg.online.model_dump(exclude_unset=True), online)
    if settings.top_clusters is None:
        settings = settings.model_copy(update={"top_clusters": search.top_clusters})
    matcher: Matcher[Any] = build_block("matcher", cfg.matcher)
    descriptor: DescriptorExtractor[Any] = build_block("descriptor", cfg.descriptor)
    share_distance(descriptor, matcher)
    chosen = verifier if verifier is not None else cfg.verifier
    return Assembly(
        name=cfg.name,
        descriptor=descriptor,
        matcher=matcher,
        clusterer=build_block("clusterer", cfg.clusterer)
        if search.coarse_to_fine and cfg.clusterer is not None else None,
        verifier=make_verifier(chosen),
        search=search,
        recent=recent_policy(matcher, settings),
        online=settings,
        config=cfg,
        resolved=resolved,
    )


def from_components(descriptor: DescriptorExtractor[Any], matcher: Matcher[Any], *,
                    clusterer: Clusterer[Any] | None = None, verifier: VerifierSpec = None,
                    config: dict[str, Any] | None = None, name: str = "detector",
                    **online: Any) -> Assembly:
    """An assembly of components built elsewhere (``config``: a resolved mapping to record)."""
    settings = online_settings({}, online)
    share_distance(descriptor, matcher)
    top = settings.top_clusters or DEFAULT_TOP_CLUSTERS
    settings = settings.model_copy(update={"top_clusters": top})
    return Assembly(name=name, descriptor=descriptor, matcher=matcher, clusterer=clusterer,
                    verifier=make_verifier(verifier),
                    search=SearchPolicy(clusterer is not None, top),
                    recent=recent_policy(matcher, settings), online=settings, config=None,
                    resolved=config)


def from_blocks(blocks: dict[str, Any], online: dict[str, Any],
                config: dict[str, Any] | None, *, source: str | Path) -> Assembly:
    """Rebuild an assembly from the blocks a saved map recorded (errors name ``source``)."""
    try:
        parts = {k: None if blocks.get(k) is None else build_block(k, blocks[k])
                 for k in ("descriptor", "matcher", "clusterer", "verifier")}
    except (KeyError, TypeError, ValueError) as exc:
        raise DataError(f"{source}: the saved component blocks are malformed: {exc}") from exc
    if parts["descriptor"] is None or parts["matcher"] is None:
        raise DataError(f"{source}: the saved database names no descriptor or no matcher")
    return from_components(parts["descriptor"], parts["matcher"], clusterer=parts["clusterer"],
                           verifier=parts["verifier"], config=config, **online)


def share_distance(descriptor: DescriptorExtractor[Any], matcher: Matcher[Any]) -> None:
    """A descriptor with its own distance hands it to the matcher, which then ranks by it;
    a matcher that takes one descriptor size refuses any other here, before any data."""
    need = matcher.expected_dim
    if need is not None and need != descriptor.dim:
        raise ConfigError(f"matcher '{matcher.name}' takes {need}-d descriptors, but "
                          f"descriptor '{descriptor.name}' with these parameters gives "
                          f"{descriptor.dim}-d ones; use a matcher that takes any size "
                          f"(single_frame, seqslam) or change descriptor.params",
                          key="matcher.type")
    matcher.distance_fn = descriptor.distance if descriptor.has_own_distance else None


def make_verifier(v: VerifierSpec) -> Verifier[Any] | None:
    """A verifier from a registered name, a ``{type, params}`` block or an instance; the
    no-op ``none`` and None both mean no verification."""
    if v is None:
        return None
    if isinstance(v, Verifier):
        built: Verifier[Any] = v
    elif isinstance(v, str):
        built = build_block("verifier", ComponentBlock(type=v))
    elif isinstance(v, ComponentBlock):
        built = build_block("verifier", v)
    else:
        built = build_block("verifier", dict(v))
    return None if built.name == "none" else built
