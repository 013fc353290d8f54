"""The sweep file: a base pipeline, datasets, axes (with ``zip`` and ``exclude``), expanded
into named runs whose configs are each validated like a pipeline config.

An axis is a key path into the base config (``matcher.params.ds``) with a list of values. At a
component key (``descriptor``, ``clusterer``, ``matcher``) a value may be a registry name or a
whole block ``{type, params, label}``; ``label`` names the value in run names and tables.
"""

from __future__ import annotations

import copy
import difflib
import hashlib
import itertools
import json
import logging
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from seqlpd.config.loader import find_config, merge, read_yaml, resolve_config, resolve_extends
from seqlpd.config.schema import COMPONENT_KEYS
from seqlpd.errors import ConfigError, did_you_mean

logger = logging.getLogger(__name__)

_LABEL_OK = re.compile(r"[^A-Za-z0-9_.-]+")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class SweepFile(_Strict):
    """The schema of a sweep YAML (before key paths are checked against the base)."""

    name: str = Field(..., pattern=r"^[A-Za-z0-9_.-]+$")
    description: str = ""
    base: str | dict[str, Any] = Field(..., description="pipeline config path/name, or a "
                                       "pipeline mapping (which may use extends:)")
    datasets: list[dict[str, Any]] = Field(..., min_length=1)
    axes: dict[str, list[Any]] = Field(default_factory=dict)
    zip: list[list[str]] = Field(default_factory=list)
    exclude: list[dict[str, Any]] = Field(default_factory=list)


@dataclass(frozen=True)
class RunSpec:
    """One expanded run: its name, the label of each varied axis, and its resolved config."""

    name: str
    dataset: str
    axes: dict[str, str]
    config: dict[str, Any]

    @property
    def config_hash(self) -> str:
        """Hash of the resolved config, used to tell whether a finished run is still current."""
        return stable_hash(self.config)


@dataclass
class Sweep:
    """A loaded sweep: its runs, the varied axes and how many combinations were excluded."""

    name: str
    description: str
    file: str | None
    runs: list[RunSpec]
    axis_names: list[str]
    n_excluded: int = 0
    datasets: list[str] = field(default_factory=list)


def stable_hash(obj: Any) -> str:
    """SHA-256 of the canonical JSON of ``obj`` (sorted keys, no whitespace)."""
    text = json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def load_sweep(source: str | Path | dict[str, Any]) -> Sweep:
    """Read, validate and expand a sweep file (or mapping) into named, validated runs."""
    if isinstance(source, dict):
        data, file, path = copy.deepcopy(source), None, None
    else:
        path = Path(source)
        if not path.is_file():
            raise ConfigError("sweep file not found", file=str(path))
        data, file = read_yaml(path), str(path)
    try:
        spec = SweepFile.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        key = ".".join(str(p) for p in err["loc"])
        hint = ""
        if err["type"] == "extra_forbidden":
            hint = did_you_mean(str(err["loc"][-1]), SweepFile.model_fields) + \
                "; valid keys: " + ", ".join(SweepFile.model_fields)
        raise ConfigError(f"{err['msg']}{hint}", file=file, key=key) from exc
    base = _load_base(spec.base, path, file)
    datasets = [_dataset_entry(d, i, file) for i, d in enumerate(spec.datasets)]
    valid = valid_paths(base, spec.axes)
    for key in spec.axes:
        check_path(key, valid, file=file)
        if not spec.axes[key]:
            raise ConfigError("an axis needs at least one value", file=file, key=f"axes.{key}")
    groups = _groups(spec, file)
    runs, excluded = _expand(spec, base, datasets, groups, file)
    if not runs:
        raise ConfigError("every combination is excluded: no run is left", file=file,
                          key="exclude")
    return Sweep(spec.name, spec.description, file, runs, list(spec.axes), excluded,
                 [label for label, _ in datasets])


def _load_base(base: str | dict[str, Any], path: Path | None, file: str | None
               ) -> dict[str, Any]:
    """The base pipeline, resolved and validated, with every default filled in."""
    if isinstance(base, str):
        data = resolve_extends(find_config(base, relative_to=path))
    else:
        data = copy.deepcopy(base)
        parent = data.pop("extends", None)
        if parent is not None:
            if not isinstance(parent, str):
                raise ConfigError(f"'extends' must be a file name, got {parent!r}", file=file,
                                  key="base.extends")
            data = merge(resolve_extends(find_config(parent, relative_to=path)), data)
    return resolve_config(data, file=file).model_dump(mode="json")


def _dataset_entry(d: dict[str, Any], i: int, file: str | None) -> tuple[str, dict[str, Any]]:
    d = dict(d)
    label = d.pop("label", None)
    if "type" not in d:
        raise ConfigError("a dataset needs 'type' (and optionally 'params' and 'label')",
                          file=file, key=f"datasets.{i}")
    extra = set(d) - {"type", "params"}
    if extra:
        raise ConfigError(f"unknown key(s) {sorted(extra)}; valid: type, params, label",
                          file=file, key=f"datasets.{i}")
    return _label(label or d["type"]), {"type": d["type"], "params": d.get("params", {})}


def valid_paths(base: dict[str, Any], axes: dict[str, list[Any]]) -> list[str]:
    """Every key path an axis may vary: the base config's keys (defaults included) and the
    parameters of each component type the base or an axis puts at a component key."""
    from seqlpd.plugins.registry import get_registry

    out = sorted(set(_flatten(base)) | set(COMPONENT_KEYS))
    reg = get_registry()
    for key, kind in COMPONENT_KEYS.items():
        types = {base[key]["type"]} if isinstance(base.get(key), dict) else set()
        types |= {_block(v)["type"] for v in axes.get(key, []) if _is_block_like(v)}
        for t in types:
            if t in reg.names(kind):
                out += [f"{key}.params.{p}" for p in reg.get(kind, t).cls.Params.model_fields]
    return sorted(set(out))


def _flatten(d: dict[str, Any], prefix: str = "") -> list[str]:
    out = []
    for k, v in d.items():
        p = f"{prefix}{k}"
        out.append(p)
        if isinstance(v, dict):
            out += _flatten(v, p + ".")
    return out


def check_path(key: str, valid: list[str], *, file: str | None = None) -> None:
    """Raise a ConfigError naming ``key`` and the nearest valid path when it does not exist."""
    if key == "dataset":
        raise ConfigError("vary datasets with the top-level 'datasets' list, not an axis",
                          file=file, key="axes.dataset")
    if key in valid:
        return
    near = difflib.get_close_matches(key, valid, n=1, cutoff=0.0)
    hint = f"; nearest valid path: '{near[0]}'" if near else ""
    raise ConfigError(f"key path '{key}' does not exist in the base config{hint}", file=file,
                      key=f"axes.{key}")


def _is_block_like(v: Any) -> bool:
    return isinstance(v, str) or (isinstance(v, dict) and "type" in v)


def _block(v: Any) -> dict[str, Any]:
    """A component axis value as a block (a bare name means default params)."""
    if isinstance(v, str):
        return {"type": v, "params": {}}
    return {k: copy.deepcopy(x) for k, x in v.items() if k != "label"}


def _label(v: Any) -> str:
    if isinstance(v, dict):
        v = v.get("label") or v.get("type")
    if isinstance(v, float):
        v = f"{v:g}"
    return _LABEL_OK.sub("_", str(v)).strip("_") or "x"


def _groups(spec: SweepFile, file: str | None) -> list[list[str]]:
    """Axes grouped so that each zip group varies together and the rest independently."""
    seen: set[str] = set()
    groups = []
    for i, group in enumerate(spec.zip):
        for key in group:
            if key not in spec.axes:
                raise ConfigError(f"'{key}' is not an axis{did_you_mean(key, spec.axes)}; "
                                  f"axes: {', '.join(spec.axes)}", file=file, key=f"zip.{i}")
            if key in seen:
                raise ConfigError(f"'{key}' is in more than one zip group", file=file,
                                  key=f"zip.{i}")
            seen.add(key)
        lengths = {key: len(spec.axes[key]) for key in group}
        if len(set(lengths.values())) > 1:
            raise ConfigError(f"zipped axes need equally long value lists, got {lengths}",
                              file=file, key=f"zip.{i}")
        groups.append(list(group))
    return groups + [[k] for k in spec.axes if k not in seen]


def _expand(spec: SweepFile, base: dict[str, Any], datasets: list[tuple[str, dict[str, Any]]],
            groups: list[list[str]], file: str | None) -> tuple[list[RunSpec], int]:
    for i, rule in enumerate(spec.exclude):
        for key in rule:
            if key not in spec.axes and key != "dataset":
                raise ConfigError(f"exclude rule names '{key}', which is not an axis"
                                  f"{did_you_mean(key, [*spec.axes, 'dataset'])}", file=file,
                                  key=f"exclude.{i}")
    choices = [list(zip(*(spec.axes[k] for k in g), strict=True)) for g in groups]
    runs: list[RunSpec] = []
    names: set[str] = set()
    excluded, used = 0, [0] * len(spec.exclude)
    for ds_label, ds_block in datasets:
        for combo in itertools.product(*choices):
            values = {k: v for g, vals in zip(groups, combo, strict=True)
                      for k, v in zip(g, vals, strict=True)}
            labels = {k: _label(v) for k, v in values.items()}
            hit = [i for i, r in enumerate(spec.exclude)
                   if all(_rule_matches(k, want, ds_label, values) for k, want in r.items())]
            if hit:
                used[hit[0]] += 1
                excluded += 1
                continue
            cfg = copy.deepcopy(base)
            cfg["dataset"] = copy.deepcopy(ds_block)
            for key in sorted(values, key=lambda k: k.count(".")):
                _set(cfg, key, values[key])
            name = "__".join([ds_label, *(_axis_label(k, labels[k]) for k in spec.axes)])
            name = name if name not in names else f"{name}__{len(runs)}"
            names.add(name)
            cfg["name"] = name
            try:
                resolved = resolve_config(cfg, file=file).model_dump(mode="json")
            except ConfigError as exc:
                raise ConfigError(f"run '{name}' is invalid: {exc}; fix the axis values or add "
                                  f"an exclude rule for this combination", file=file) from exc
            runs.append(RunSpec(name, ds_label, labels, resolved))
    for i, n in enumerate(used):
        if n == 0:
            logger.warning("%s: exclude rule %d (%s) matches no run", file or "sweep", i,
                           spec.exclude[i])
    return runs, excluded


def _axis_label(key: str, label: str) -> str:
    if key in COMPONENT_KEYS:
        return label
    return f"{key.rsplit('.', 1)[-1]}{label}"


def _rule_matches(key: str, want: Any, ds_label: str, values: dict[str, Any]) -> bool:
    wants = want if isinstance(want, list) else [want]
    if key == "dataset":
        return ds_label in [str(w) for w in wants]
    v = values[key]
    if isinstance(v, (str, dict)) and key in COMPONENT_KEYS:
        names = {_label(v), _block(v)["type"]}
        return any(str(w) in names if not isinstance(w, dict) else _block(w) == _block(v)
                   for w in wants)
    return any(w == v for w in wants)


def _set(cfg: dict[str, Any], key: str, value: Any) -> None:
    parts = key.split(".")
    if len(parts) == 1 and key in COMPONENT_KEYS:
        # merge() replaces a block whose type changes, so old params never leak across types
        cfg.update(merge(cfg, {key: _block(value)}))
        return
    node = cfg
    for p in parts[:-1]:
        if not isinstance(node.get(p), dict):
            node[p] = {}
        node = node[p]
    node[parts[-1]] = copy.deepcopy(value)
