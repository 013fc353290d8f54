"""Loading plugins: the default (built-in) ones, then the ``seqlpd`` entry-point group.

Environment variables:

``SEQLPD_PLUGINS``
    Comma-separated entry-point names (or distribution names) of third-party plugins to load.
    Unset: all installed plugins load. Set but empty: none do. Built-in plugins always load.
``SEQLPD_DISABLE_PLUGINS``
    Comma-separated plugin names that must not load: entry-point names, distribution names,
    or built-in module names such as ``seqlpd.descriptors.plugin``.
``SEQLPD_TRACE_PLUGINS``
    Set to 1 to log every hook call at DEBUG level (``seqlpd -vv ...`` shows them).
"""

from __future__ import annotations

import importlib
import logging
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from importlib import metadata
from typing import Any

import pluggy

from seqlpd._version import __version__
from seqlpd.plugins import hookspecs

logger = logging.getLogger(__name__)

ENTRY_POINT_GROUP = "seqlpd"
ENV_PLUGINS = "SEQLPD_PLUGINS"
ENV_DISABLE = "SEQLPD_DISABLE_PLUGINS"
ENV_TRACE = "SEQLPD_TRACE_PLUGINS"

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
    """A plugin (or one of its components) that failed to load; the rest keep working."""

    name: str
    distribution: str
    version: str
    error: str

    def to_dict(self) -> dict[str, str]:
        """A JSON-friendly view."""
        return {"plugin": self.name, "distribution": self.distribution,
                "version": self.version, "error": self.error}


def env_list(var: str) -> list[str] | None:
    """Comma-separated names from environment variable ``var``; None when it is unset."""
    raw = os.environ.get(var)
    if raw is None:
        return None
    return [s.strip() for s in raw.split(",") if s.strip()]


def _entry_points() -> Iterable[Any]:
    """The installed ``seqlpd`` entry points (a seam that tests monkeypatch)."""
    return metadata.entry_points(group=ENTRY_POINT_GROUP)


def new_manager() -> pluggy.PluginManager:
    """An empty plugin manager with seqlpd's hook specs, tracing if ``SEQLPD_TRACE_PLUGINS=1``."""
    pm = pluggy.PluginManager(hookspecs.PROJECT)
    pm.add_hookspecs(hookspecs)
    if os.environ.get(ENV_TRACE, "").strip().lower() in {"1", "true", "yes", "on"}:
        pm.trace.root.setwriter(logger.debug)
        pm.enable_tracing()
    return pm


def register_plugin(pm: pluggy.PluginManager, plugin: object, info: PluginInfo,
                    broken: list[BrokenPlugin]) -> bool:
    """Register one plugin object; on failure record it in ``broken`` and leave ``pm`` clean."""
    try:
        pm.register(plugin, name=info.name)
    except Exception as exc:  # e.g. a hook implementation whose arguments match no spec
        logger.debug("plugin %s failed to register", info.name, exc_info=True)
        broken.append(BrokenPlugin(info.name, info.distribution, info.version, describe(exc)))
        return False
    try:
        # Earlier plugins already passed, so a failure here is this plugin's (a misspelt hook).
        pm.check_pending()
    except pluggy.PluginValidationError as exc:
        pm.unregister(name=info.name)
        broken.append(BrokenPlugin(info.name, info.distribution, info.version,
                                   f"{describe(exc)}; known hooks: "
                                   f"{', '.join(hookspecs.HOOK_KINDS)}"))
        return False
    return True


def load_plugins(
    default_plugins: Sequence[str] | None = None,
) -> tuple[pluggy.PluginManager, dict[str, PluginInfo], list[BrokenPlugin]]:
    """Create the plugin manager and load every allowed plugin; failures are collected.

    ``default_plugins`` overrides :data:`DEFAULT_PLUGINS` (for tests). Returns the manager,
    the loaded plugins by name, and the plugins that failed to import or register.
    """
    pm = new_manager()
    disabled = set(env_list(ENV_DISABLE) or [])
    allowed = env_list(ENV_PLUGINS)
    infos: dict[str, PluginInfo] = {}
    broken: list[BrokenPlugin] = []

    for modname in DEFAULT_PLUGINS if default_plugins is None else default_plugins:
        if modname in disabled:
            logger.info("built-in plugin %s disabled by %s", modname, ENV_DISABLE)
            continue
        info = PluginInfo(modname, "seqlpd", __version__)
        try:
            module = importlib.import_module(modname)
        except (Exception, SystemExit) as exc:  # a broken plugin must not take the others down
            logger.debug("built-in plugin %s failed to import", modname, exc_info=True)
            broken.append(BrokenPlugin(modname, info.distribution, info.version, describe(exc)))
            continue
        if register_plugin(pm, module, info, broken):
            infos[modname] = info

    for ep in _entry_points():
        dist = ep.dist.name if getattr(ep, "dist", None) is not None else "?"
        version = ep.dist.version if getattr(ep, "dist", None) is not None else "?"
        names = {ep.name, dist}
        if names & disabled or (allowed is not None and not names & set(allowed)):
            logger.info("plugin %s (%s) not loaded: excluded by %s/%s", ep.name, dist,
                        ENV_PLUGINS, ENV_DISABLE)
            continue
        info = PluginInfo(ep.name, dist, version)
        if ep.name in infos:
            broken.append(BrokenPlugin(ep.name, dist, version,
                                       f"plugin name '{ep.name}' is already used by "
                                       f"distribution {infos[ep.name].distribution}"))
            continue
        try:
            plugin = ep.load()
        except (Exception, SystemExit) as exc:  # a sys.exit() at import too: reported by name
            logger.debug("plugin %s (%s) failed to load", ep.name, dist, exc_info=True)
            broken.append(BrokenPlugin(ep.name, dist, version, describe(exc)))
            continue
        if register_plugin(pm, plugin, info, broken):
            infos[ep.name] = info
    return pm, infos, broken


def describe(exc: BaseException) -> str:
    """``"TypeName: message"`` for an exception, as shown for broken plugins."""
    return f"{type(exc).__name__}: {exc}"
