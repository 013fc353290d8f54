"""seqlpd: LiDAR loop-closure detection and place recognition, after SeqLPD (IROS 2019).

The public API is the names in ``__all__``; everything else may change between releases.
Names are imported lazily so that ``import seqlpd`` stays light (no torch, no sklearn).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from seqlpd._version import __version__

_PUBLIC: dict[str, str] = {
    # component interfaces and the parameter base
    "Component": "seqlpd.core.component",
    "Params": "seqlpd.core.component",
    "DescriptorExtractor": "seqlpd.core.descriptor",
    "Clusterer": "seqlpd.core.clusterer",
    "Matcher": "seqlpd.core.matcher",
    "Verifier": "seqlpd.core.verifier",
    "Verification": "seqlpd.core.verifier",
    "Dataset": "seqlpd.core.dataset",
    # plain data types
    "Frame": "seqlpd.types",
    "Candidate": "seqlpd.types",
    "MatchResult": "seqlpd.types",
    "ClusterResult": "seqlpd.types",
    "Closure": "seqlpd.types",
    # errors
    "SeqlpdError": "seqlpd.errors",
    "ConfigError": "seqlpd.errors",
    "DataError": "seqlpd.errors",
    "InputError": "seqlpd.errors",
    "RegistryError": "seqlpd.errors",
    # plugins and construction
    "hookimpl": "seqlpd.plugins.hookspecs",
    "Register": "seqlpd.plugins.hookspecs",
    "build": "seqlpd.plugins.registry",
    "get_registry": "seqlpd.plugins.registry",
    # pipelines
    "load_config": "seqlpd.config.loader",
    "OnlineParams": "seqlpd.config.schema",
    "Assembly": "seqlpd.assembly",
    "assemble": "seqlpd.assembly",
    "Pipeline": "seqlpd.pipeline.pipeline",
    "LoopDetector": "seqlpd.online.detector",
}

__all__ = [
    "Assembly",
    "Candidate",
    "Closure",
    "ClusterResult",
    "Clusterer",
    "Component",
    "ConfigError",
    "DataError",
    "Dataset",
    "DescriptorExtractor",
    "Frame",
    "InputError",
    "LoopDetector",
    "MatchResult",
    "Matcher",
    "OnlineParams",
    "Params",
    "Pipeline",
    "Register",
    "RegistryError",
    "SeqlpdError",
    "Verification",
    "Verifier",
    "__version__",
    "assemble",
    "build",
    "get_registry",
    "hookimpl",
    "load_config",
]


def __getattr__(name: str) -> Any:
    module = _PUBLIC.get(name)
    if module is None:
        raise AttributeError(f"module 'seqlpd' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)


if TYPE_CHECKING:
    from seqlpd.assembly import Assembly, assemble
    from seqlpd.config.loader import load_config
    from seqlpd.config.schema import OnlineParams
    from seqlpd.core.clusterer import Clusterer
    from seqlpd.core.component import Component, Params
    from seqlpd.core.dataset import Dataset
    from seqlpd.core.descriptor import DescriptorExtractor
    from seqlpd.core.matcher import Matcher
    from seqlpd.core.verifier import Verification, Verifier
    from seqlpd.errors import ConfigError, DataError, InputError, RegistryError, SeqlpdError
    from seqlpd.online.detector import LoopDetector
    from seqlpd.pipeline.pipeline import Pipeline
    from seqlpd.plugins.hookspecs import Register, hookimpl
    from seqlpd.plugins.registry import build, get_registry
    from seqlpd.types import Candidate, Closure, ClusterResult, Frame, MatchResult
