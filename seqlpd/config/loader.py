"""Load a pipeline YAML: ``safe_load``, resolve ``extends:``, validate every key.

Errors name the file, the key path and the bad value, suggest the nearest valid name and
list the available ones. A config never executes code: there are no import paths.
"""

from __future__ import annotations

import copy
import os
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from seqlpd.config.schema import COMPONENT_KEYS, PipelineConfig
from seqlpd.core.component import validate_params
from seqlpd.errors import ConfigError, RegistryError, did_you_mean


def builtin_config_dir() -> Path:
    """Folder of the configs shipped with seqlpd (the repository's ``configs/``, linked into
    the package as ``seqlpd/configs`` so that wheels carry it)."""
    return Path(__file__).resolve().parents[1] / "configs"


def find_config(ref: str | os.PathLike[str], *, relative_to: Path | None = None) -> Path:
    """Resolve a config reference: a path, a path relative to a file, or a built-in name."""
    ref = Path(ref)
    tries = [ref] if ref.is_absolute() else [
        *([relative_to.parent / ref] if relative_to else []), ref, builtin_config_dir() / ref,
        builtin_config_dir() / ref.with_suffix(".yaml")]
    for p in tries:
        if p.is_file():
            return p
    names = sorted(p.name for p in builtin_config_dir().glob("*.yaml"))
    where = f" (referenced from {relative_to})" if relative_to else ""
    raise ConfigError(f"config file not found{where}: tried {', '.join(map(str, tries))}; "
                      f"built-in configs: {', '.join(names)}", file=str(ref))


#: Aliases a config may use (``*name``); each expands its anchor again, so a few nested ones
#: make a "billion laughs" document that exhausts memory.
MAX_ALIASES = 64


class _ConfigLoader(yaml.SafeLoader):
    """``SafeLoader`` that refuses duplicate keys and more than ``MAX_ALIASES`` aliases."""

    aliases = 0

    def compose_node(self, parent: Any, index: Any) -> Any:
        if self.check_event(yaml.AliasEvent):
            self.aliases += 1
            if self.aliases > MAX_ALIASES:
                raise yaml.YAMLError(f"more than {MAX_ALIASES} aliases (*name); a config needs "
                                     f"few, and many expand into a document too large to hold")
        return super().compose_node(parent, index)

    def construct_mapping(self, node: Any, deep: bool = False) -> Any:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r}", key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


def read_yaml(path: Path) -> dict[str, Any]:
    """``safe_load`` a pipeline's YAML mapping, with errors naming the file."""
    data = load_yaml_file(path)
    if data is None:
        raise ConfigError("the file is empty; a pipeline needs at least 'descriptor' and "
                          "'matcher'", file=str(path))
    if not isinstance(data, dict):
        raise ConfigError(f"expected a mapping at the top level, got {type(data).__name__}",
                          file=str(path))
    return data


def load_yaml_file(path: Path) -> Any:
    """Parse a YAML file safely: no tags that build objects, no duplicate keys, at most
    ``MAX_ALIASES`` aliases, UTF-8 only; errors name the file."""
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"not UTF-8 text ({exc.reason} at byte {exc.start})",
                          file=str(path)) from exc
    try:
        data = yaml.load(text, Loader=_ConfigLoader)
    except yaml.YAMLError as exc:
        msg = str(exc)
        raise ConfigError(f"invalid YAML: {msg[:500]}{' ...' if len(msg) > 500 else ''}",
                          file=str(path)) from exc
    return data


def merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """Deep-merge ``over`` into ``base``. A component block whose ``type`` changes is replaced
    whole, so parameters of the old component never leak into the new one."""
    out = copy.deepcopy(base)
    for key, value in over.items():
        old = out.get(key)
        if isinstance(old, dict) and isinstance(value, dict) and not (
                "type" in value and old.get("type") != value["type"]):
            out[key] = merge(old, value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def resolve_extends(path: Path, seen: tuple[Path, ...] = ()) -> dict[str, Any]:
    """Read a YAML file and merge its ``extends:`` chain (parents found beside each file)."""
    path = path.resolve()
    if path in seen:
        chain = " -> ".join(str(p) for p in (*seen, path))
        raise ConfigError(f"'extends' forms a cycle: {chain}", file=str(path), key="extends")
    data = read_yaml(path)
    parent = data.pop("extends", None)
    if parent is None:
        return data
    if not isinstance(parent, str):
        raise ConfigError(f"'extends' must be a file name, got {parent!r}", file=str(path),
                          key="extends")
    return merge(resolve_extends(find_config(parent, relative_to=path), (*seen, path)), data)


def resolve_config(data: dict[str, Any], *, file: str | None = None) -> PipelineConfig:
    """Validate a config mapping (``extends`` already resolved) and every component in it."""
    try:
        cfg = PipelineConfig.model_validate(data)
    except ValidationError as exc:
        raise _schema_error(exc, file) from exc
    from seqlpd.plugins.registry import get_registry

    reg = get_registry()
    for key, kind in COMPONENT_KEYS.items():
        block = getattr(cfg, key)
        if block is None:
            continue
        try:
            spec = reg.get(kind, block.type)
        except RegistryError as exc:
            raise ConfigError(str(exc), file=file, key=f"{key}.type") from exc
        validate_params(spec.cls, block.params, prefix=f"{key}.params", file=file)
    return cfg


def load_config(source: str | os.PathLike[str] | dict[str, Any] | PipelineConfig
                ) -> tuple[PipelineConfig, dict[str, Any]]:
    """Load and validate a pipeline; return it and the resolved mapping (to save with results).

    ``source`` is a YAML path, a built-in config name, a mapping, or an already validated
    :class:`PipelineConfig` (returned as it is)."""
    if isinstance(source, PipelineConfig):
        return source, source.model_dump(mode="json")
    if isinstance(source, dict):
        data, file = copy.deepcopy(source), None
        if "extends" in data:
            parent = find_config(data.pop("extends"))
            data = merge(resolve_extends(parent), data)
    else:
        path = find_config(source)
        data, file = resolve_extends(path), str(path)
    cfg = resolve_config(data, file=file)
    return cfg, cfg.model_dump(mode="json")


def _schema_error(exc: ValidationError, file: str | None) -> ConfigError:
    err = exc.errors()[0]
    loc = [str(p) for p in err["loc"]]
    key = ".".join(loc)
    if err["type"] == "extra_forbidden":
        parent = _model_at(loc[:-1])
        valid = list(parent.model_fields) if parent is not None else []
        return ConfigError(f"unknown key '{loc[-1]}'{did_you_mean(loc[-1], valid)}; valid keys: "
                           f"{', '.join(valid)}", file=file, key=key)
    if err["type"] == "missing":
        return ConfigError("required key is missing", file=file, key=key)
    return ConfigError(f"{err['msg']} (got {err.get('input')!r})", file=file, key=key or None)


def _model_at(loc: list[str]) -> Any:
    """The pydantic model class found by walking ``loc`` down from PipelineConfig."""
    model: Any = PipelineConfig
    for part in loc:
        field = model.model_fields.get(part)
        if field is None:
            return None
        ann = field.annotation
        args = getattr(ann, "__args__", None) or (ann,)
        model = next((a for a in args if isinstance(a, type) and hasattr(a, "model_fields")),
                     None)
        if model is None:
            return None
    return model
