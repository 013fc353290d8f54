"""The component registry: every registered component, by kind and name."""

from __future__ import annotations

import re
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel

from seqlpd.core.component import Component, Params, validate_params
from seqlpd.errors import RegistryError, available, did_you_mean
from seqlpd.plugins.hookspecs import HOOK_KINDS
from seqlpd.plugins.manager import BrokenPlugin, PluginInfo, load_plugins

_NAME = re.compile(r"^[a-z][a-z0-9_]*$")


@dataclass(frozen=True)
class ComponentSpec:
    """A registered component and where it came from."""

    kind: str
    name: str
    cls: type[Component]
    plugin: str
    distribution: str
    version: str

    @property
    def summary(self) -> str:
        """First line of the class docstring, or its ``summary``."""
        doc = self.cls.summary or (self.cls.__doc__ or "").strip().splitlines()[0:1]
        return doc if isinstance(doc, str) else (doc[0] if doc else "")

    def defaults(self) -> dict[str, Any]:
        """Parameter defaults; required parameters map to ``"<required>"``."""
        return {k: (f.default if not f.is_required() else "<required>")
                for k, f in self.cls.Params.model_fields.items()}

    def to_dict(self) -> dict[str, Any]:
        """A JSON-friendly view, as printed by ``seqlpd plugins --json``."""
        out: dict[str, Any] = {"kind": self.kind, "name": self.name, "plugin": self.plugin,
                               "distribution": self.distribution, "version": self.version,
                               "summary": self.summary, "params": _jsonable(self.defaults())}
        info = getattr(self.cls, "info", None)
        if callable(info):
            out.update(info())
        return out


def _jsonable(d: dict[str, Any]) -> dict[str, Any]:
    return {k: (v if isinstance(v, (int, float, str, bool, type(None), list)) else repr(v))
            for k, v in d.items()}


class Registry:
    """Components by ``(kind, name)``, plus the plugins that failed to load."""

    def __init__(self) -> None:
        self.specs: dict[tuple[str, str], ComponentSpec] = {}
        self.plugins: dict[str, PluginInfo] = {}
        self.broken: list[BrokenPlugin] = []

    def names(self, kind: str) -> list[str]:
        """Registered names of one kind, sorted."""
        return sorted(n for k, n in self.specs if k == kind)

    def kinds(self) -> list[str]:
        """All component kinds."""
        return list(HOOK_KINDS.values())

    def get(self, kind: str, name: str) -> ComponentSpec:
        """Look a component up; the error suggests the nearest name and lists the rest."""
        if kind not in self.kinds():
            raise RegistryError(f"unknown component kind '{kind}'{did_you_mean(kind, self.kinds())};"
                                f" {available(self.kinds())}")
        spec = self.specs.get((kind, name))
        if spec is None:
            names = self.names(kind)
            hint = "".join(f"; plugin '{b.name}' failed to load: {b.error}" for b in self.broken)
            raise RegistryError(f"unknown {kind} '{name}'{did_you_mean(name, names)}; "
                                f"{available(names)}{hint}")
        return spec

    def build(self, kind: str, name: str, **params: Any) -> Any:
        """Construct a registered component with validated parameters."""
        spec = self.get(kind, name)
        validate_params(spec.cls, params)
        return spec.cls(**params)

    def add(self, kind: str, cls: type[Any], info: PluginInfo) -> None:
        """Register ``cls`` as a ``kind`` component from plugin ``info``."""
        check_component(kind, cls)
        key = (kind, cls.name)
        if key in self.specs:
            old = self.specs[key]
            raise RegistryError(
                f"{kind} '{cls.name}' is registered twice: by plugin '{old.plugin}' "
                f"(distribution {old.distribution} {old.version}) and by plugin '{info.name}' "
                f"(distribution {info.distribution} {info.version}); uninstall one, or disable "
                f"one with SEQLPD_DISABLE_PLUGINS")
        self.specs[key] = ComponentSpec(kind, cls.name, cls, info.name, info.distribution,
                                        info.version)


def check_component(kind: str, cls: Any) -> None:
    """Reject a class that cannot be a ``kind`` component, naming it and the reason."""
    from seqlpd import core

    base = {"descriptor": core.DescriptorExtractor, "clusterer": core.Clusterer,
            "matcher": core.Matcher, "verifier": core.Verifier, "dataset": core.Dataset}[kind]
    label = getattr(cls, "__name__", repr(cls))
    if not (isinstance(cls, type) and issubclass(cls, base)):
        raise RegistryError(f"{label} registered as a {kind} but is not a subclass of "
                            f"seqlpd.{base.__name__}")
    if not _NAME.match(getattr(cls, "name", "") or ""):
        raise RegistryError(f"{label}: component name {cls.name!r} must match [a-z][a-z0-9_]*")
    params = getattr(cls, "Params", None)
    if not (isinstance(params, type) and issubclass(params, BaseModel)):
        raise RegistryError(f"{kind} '{cls.name}': Params must be a seqlpd.Params subclass")
    if params.model_config.get("extra") != "forbid" or not issubclass(params, Params):
        raise RegistryError(f"{kind} '{cls.name}': Params must derive from seqlpd.Params so "
                            f"that unknown keys are rejected")
    try:
        params.model_json_schema()
    except Exception as exc:  # the schema must be documentable
        raise RegistryError(f"{kind} '{cls.name}': invalid parameter schema: {exc}") from exc


_lock = threading.Lock()
_registry: Registry | None = None


def get_registry(*, reload: bool = False) -> Registry:
    """The process-wide registry, built on first use from all loadable plugins."""
    global _registry
    with _lock:
        if _registry is None or reload:
            _registry = _collect()
        return _registry


def _collect() -> Registry:
    pm, infos, broken = load_plugins()
    reg = Registry()
    reg.plugins, reg.broken = infos, list(broken)
    for plugin_name, info in infos.items():
        others = [p for n, p in pm.list_name_plugin() if n != plugin_name]
        for hook, kind in HOOK_KINDS.items():
            caller = pm.subset_hook_caller(hook, remove_plugins=others)

            def register(cls: type[Any], _kind: str = kind, _info: PluginInfo = info) -> None:
                reg.add(_kind, cls, _info)
            try:
                caller(register=register)
            except RegistryError as exc:
                if "registered twice" in str(exc):
                    raise
                reg.broken.append(BrokenPlugin(info.name, info.distribution, info.version,
                                               str(exc)))
    return reg


def build(kind: str, name: str, **params: Any) -> Any:
    """Construct any registered component by kind and name, with validated parameters."""
    return get_registry().build(kind, name, **params)


RegisterFn = Callable[[type[Any]], None]
