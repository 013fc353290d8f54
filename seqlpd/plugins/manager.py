"""Loading plugins: the default (built-in) ones, then the ``seqlpd`` entry-point group.

Environment variables:

``SEQLPD_PLUGINS``
    Comma-separated entry-point names of third-party plugins to load. Unset: all installed
    plugins load. Set but empty: none do. Built-in plugins always load.
``SEQLPD_DISABLE_PLUGINS``
    Comma-separated plugin names (entry-point names, or built-in module names such as
    ``seqlpd.descriptors.plugin``) that must not load.
``SEQLPD_TRACE_PLUGINS``
    Set to 1 to log every hook call at DEBUG level.
"""

from __future__ import annotations

import importlib
import logging
import os
from dataclasses import dataclass
from importlib import metadata

import pluggy

from seqlpd._version import __version__
from seqlpd.plugins import hookspecs

logger = logging.getLogger(__name__)

ENTRY_POINT_GROUP = "seqlpd"

#: Built-in components register through these modules, exactly like third-party plugins.
DEFAULT_PLUGINS: tuple[str, ...] = (
    "seqlpd.descriptors.plugin",
    "seqlpd.clustering.plugin",
    "seqlpd.matching.plugin",
    "seqlpd.data.plugin",
    "seqlpd.sim.plugin",
    "seqlpd.verification.plugin",
)


@dataclass(frozen=True)
class PluginInfo:
    """Where a loaded plugin came from."""

    name: str
    distribution: str
    version: str


@dataclass(frozen=True)
class BrokenPlugin:
    """A plugin that failed to import or to register; the rest keep working."""

    name: str
    distribution: str
    version: str
    error: str


def _env_list(var: str) -> list[str] | None:
    raw = os.environ.get(var)
    if raw is None:
        return None
    return [s.strip() for s in raw.split(",") if s.strip()]


def load_plugins() -> tuple[pluggy.PluginManager, dict[str, PluginInfo], list[BrokenPlugin]]:
    """Create the plugin manager and load every allowed plugin; failures are collected."""
    pm = pluggy.PluginManager(hookspecs.PROJECT)
    pm.add_hookspecs(hookspecs)
    if os.environ.get("SEQLPD_TRACE_PLUGINS") == "1":
        pm.trace.root.setwriter(logger.debug)
        pm.enable_tracing()
    disabled = set(_env_list("SEQLPD_DISABLE_PLUGINS") or [])
    allowed = _env_list("SEQLPD_PLUGINS")
    infos: dict[str, PluginInfo] = {}
    broken: list[BrokenPlugin] = []

    for modname in DEFAULT_PLUGINS:
        if modname in disabled:
            continue
        info = PluginInfo(modname, "seqlpd", __version__)
        try:
            pm.register(importlib.import_module(modname), name=modname)
            infos[modname] = info
        except Exception as exc:  # a broken plugin must not take the others down
            broken.append(BrokenPlugin(modname, info.distribution, info.version, _describe(exc)))

    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        if ep.name in disabled or (allowed is not None and ep.name not in allowed):
            continue
        dist = ep.dist.name if ep.dist is not None else "?"
        version = ep.dist.version if ep.dist is not None else "?"
        try:
            pm.register(ep.load(), name=ep.name)
            infos[ep.name] = PluginInfo(ep.name, dist, version)
        except Exception as exc:  # reported by name, with its error
            broken.append(BrokenPlugin(ep.name, dist, version, _describe(exc)))
    pm.check_pending()
    return pm, infos, broken


def _describe(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}"
