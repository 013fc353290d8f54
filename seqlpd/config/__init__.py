"""Pipeline configuration: YAML loading with ``extends:``, and validation at every depth."""

from seqlpd.config.loader import load_config, resolve_config
from seqlpd.config.schema import ComponentBlock, PipelineConfig

__all__ = ["ComponentBlock", "PipelineConfig", "load_config", "resolve_config"]
