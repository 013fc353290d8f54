"""The component registry: every registered component, by kind and name."""

from __future__ import annotations

import logging
import re
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import pluggy
from pydantic import BaseModel, ValidationError
from pydantic_core import to_jsonable_python

from seqlpd.core.component import Component, Params, validate_params
from seqlpd.errors import RegistryError, available, did_you_mean
from seqlpd.plugins.hookspecs import HOOK_KINDS
from seqlpd.plugins.manager import BrokenPlugin, PluginInfo, describe, load_plugins

logger = logging.getLogger(__name__)

_NAME = re.compile(r"^[a-z][a-z0-9_]*$")
_CONSTRAINTS = ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum", "minLength",
                "maxLength", "minItems", "maxItems", "enum", "pattern")


class DuplicateComponentError(RegistryError):
    """Two plugins registered the same (kind, name); never resolved silently."""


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
        """The class's ``summary``, or the first line of its docstring."""
        if self.cls.summary:
            return self.cls.summary
        lines = (self.cls.__doc__ or "").strip().splitlines()
        return lines[0].strip() if lines else ""

    def defaults(self) -> dict[str, Any]:
        """Parameter defaults; required parameters map to ``"<required>"``."""
        return {k: (f.default if not f.is_required() else "<required>")
                for k, f in self.cls.Params.model_fields.items()}

    def parameters(self) -> list[dict[str, Any]]:
        """One entry per parameter: name, type, default, required, constraints, description."""
        return param_table(self.cls.Params)

    def to_dict(self, details: bool = False) -> dict[str, Any]:
        """A JSON-friendly view, as printed by ``seqlpd plugins --json``. ``details`` adds the
        component's ``info()`` (e.g. a parameter count), which may import a heavy backend
        such as torch; listing without it imports nothing a component needs to run."""
        out: dict[str, Any] = {"kind": self.kind, "name": self.name, "plugin": self.plugin,
                               "distribution": self.distribution, "version": self.version,
                               "class": f"{self.cls.__module__}.{self.cls.__qualname__}",
                               "summary": self.summary, "params": _jsonable(self.defaults()),
                               "parameters": self.parameters()}
        info = self.cls.info if details else None
        if info is not None:
            try:
                extra = _jsonable(dict(info()))
            except TypeError:
                extra = {}  # an instance method needing self: nothing class-level to add
            except Exception as exc:  # e.g. an optional backend (torch) not installed
                logger.debug("%s %s: info() failed", self.kind, self.name, exc_info=True)
                extra = {"info_error": describe(exc)}
            # extras never shadow the fields above (a component's "parameters" count, say)
            out["info"] = extra
            out.update({k: v for k, v in extra.items() if k not in out})
        return out


def param_table(params: type[BaseModel]) -> list[dict[str, Any]]:
    """Describe a Params schema field by field, from its JSON schema."""
    schema = params.model_json_schema()
    props: dict[str, Any] = schema.get("properties", {})
    required = set(schema.get("required", []))
    rows = []
    for key, field in params.model_fields.items():
        prop = props.get(field.alias or key, {})
        rows.append({
            "name": key,
            "type": _type_name(prop, schema),
            "default": None if key in required else _jsonable({"v": field.default})["v"],
            "required": key in required,
            "constraints": {c: prop[c] for c in _CONSTRAINTS if c in prop},
            "description": field.description or prop.get("description", ""),
        })
    return rows


def _type_name(prop: dict[str, Any], schema: dict[str, Any]) -> str:
    if "enum" in prop:
        return "enum"
    if "$ref" in prop:
        ref = prop["$ref"].rsplit("/", 1)[-1]
        target = schema.get("$defs", {}).get(ref, {})
        return "enum" if "enum" in target else ref
    if "anyOf" in prop:
        return " | ".join(_type_name(p, schema) for p in prop["anyOf"])
    t = prop.get("type", "any")
    if t == "array" and isinstance(prop.get("items"), dict):
        return f"array[{_type_name(prop['items'], schema)}]"
    return str(t)


def _jsonable(d: dict[str, Any]) -> dict[str, Any]:
    out = {}
    for k, v in d.items():
        try:
            out[k] = to_jsonable_python(v)
        except Exception:  # anything pydantic cannot serialise is shown by its repr
            logger.debug("parameter %s is not JSON-serialisable", k, exc_info=True)
            out[k] = repr(v)
    return out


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
            kinds = self.kinds()
            raise RegistryError(f"unknown component kind '{kind}'{did_you_mean(kind, kinds)}; "
                                f"{available(kinds)}")
        spec = self.specs.get((kind, name))
        if spec is None:
            names = self.names(kind)
            hint = "".join(f"; plugin '{b.name}' failed to load: {b.error}" for b in self.broken)
            raise RegistryError(f"unknown {kind} '{name}'{did_you_mean(name, names)}; "
                                f"{available(names)}{hint}")
        return spec

    def find(self, name: str, kind: str | None = None) -> list[ComponentSpec]:
        """Every spec called ``name`` (of ``kind`` when given), in kind order."""
        return [s for (k, n), s in sorted(self.specs.items())
                if n == name and (kind is None or k == kind)]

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
            if old.cls is cls and old.plugin == info.name:
                return  # the same plugin handing in the same class twice is harmless
            raise DuplicateComponentError(
                f"{kind} '{cls.name}' is registered twice: by plugin '{old.plugin}' "
                f"(distribution {old.distribution} {old.version}) and by plugin '{info.name}' "
                f"(distribution {info.distribution} {info.version}); uninstall one, or disable "
                f"one with SEQLPD_DISABLE_PLUGINS")
        self.specs[key] = ComponentSpec(kind, cls.name, cls, info.name, info.distribution,
                                        info.version)


def check_component(kind: str, cls: Any) -> None:
    """Reject a class that cannot be a ``kind`` component, naming it and the reason."""
    import seqlpd.core as core

    base = {"descriptor": core.DescriptorExtractor, "clusterer": core.Clusterer,
            "matcher": core.Matcher, "verifier": core.Verifier, "dataset": core.Dataset}[kind]
    label = getattr(cls, "__name__", repr(cls))
    if not (isinstance(cls, type) and issubclass(cls, base)):
        raise RegistryError(f"{label} registered as a {kind} but is not a subclass of "
                            f"seqlpd.{base.__name__}")
    name = getattr(cls, "name", "")
    if not (isinstance(name, str) and _NAME.match(name)):
        raise RegistryError(f"{label}: component name {name!r} must match [a-z][a-z0-9_]*")
    params = getattr(cls, "Params", None)
    if not (isinstance(params, type) and issubclass(params, BaseModel)):
        raise RegistryError(f"{kind} '{name}' ({label}): Params must be a seqlpd.Params subclass")
    if not issubclass(params, Params) or params.model_config.get("extra") != "forbid":
        raise RegistryError(f"{kind} '{name}' ({label}): Params must derive from seqlpd.Params "
                            f"(and keep extra='forbid') so that unknown keys are rejected")
    try:
        params.model_json_schema()
    except Exception as exc:  # the schema must be documentable
        raise RegistryError(f"{kind} '{name}' ({label}): invalid parameter schema: "
                            f"{describe(exc)}") from exc
    try:
        params()
    except ValidationError as exc:
        # Missing required keys are fine; a default that fails its own constraints is not.
        bad = [e for e in exc.errors() if e["type"] != "missing"]
        if bad:
            loc = ".".join(str(p) for p in bad[0]["loc"])
            raise RegistryError(f"{kind} '{name}' ({label}): invalid parameter schema: the "
                                f"default of '{loc}' fails validation: {bad[0]['msg']}") from exc


_lock = threading.Lock()
_registry: Registry | None = None


def get_registry(*, reload: bool = False) -> Registry:
    """The process-wide registry, built on first use from all loadable plugins."""
    global _registry
    with _lock:
        if _registry is None or reload:
            pm, infos, broken = load_plugins()
            _registry = registry_from_manager(pm, infos, broken)
        return _registry


def registry_from_manager(pm: pluggy.PluginManager, infos: dict[str, PluginInfo],
                          broken: list[BrokenPlugin] | None = None) -> Registry:
    """Call every plugin's registration hooks, one plugin at a time, and collect a Registry.

    A component that fails :func:`check_component`, or a hook that raises, marks that plugin
    broken (the plugin's other components stay registered). A duplicate ``(kind, name)``
    raises :class:`DuplicateComponentError` naming both distributions.
    """
    reg = Registry()
    reg.plugins, reg.broken = dict(infos), list(broken or [])
    for plugin_name, info in infos.items():
        others = [p for n, p in pm.list_name_plugin() if n != plugin_name]
        for hook, kind in HOOK_KINDS.items():
            caller = pm.subset_hook_caller(hook, remove_plugins=others)

            def register(cls: type[Any], _kind: str = kind, _info: PluginInfo = info) -> None:
                try:
                    reg.add(_kind, cls, _info)
                except DuplicateComponentError:
                    raise
                except RegistryError as exc:  # rejected component; its siblings still load
                    reg.broken.append(BrokenPlugin(_info.name, _info.distribution,
                                                   _info.version, str(exc)))
            try:
                caller(register=register)
            except DuplicateComponentError:
                raise
            except (Exception, SystemExit) as exc:  # e.g. a lazy import failing, a sys.exit()
                logger.debug("plugin %s: %s raised", info.name, hook, exc_info=True)
                reg.broken.append(BrokenPlugin(info.name, info.distribution, info.version,
                                               f"{hook}: {describe(exc)}"))
    return reg


def build(kind: str, name: str, **params: Any) -> Any:
    """Construct any registered component by kind and name, with validated parameters."""
    return get_registry().build(kind, name, **params)


RegisterFn = Callable[[type[Any]], None]
