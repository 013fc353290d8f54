"""Plugin machinery: pluggy hook specs, the plugin manager and the component registry."""

from seqlpd.plugins.hookspecs import hookimpl
from seqlpd.plugins.registry import ComponentSpec, Registry, build, get_registry

__all__ = ["ComponentSpec", "Registry", "build", "get_registry", "hookimpl"]
