"""The base every registered component derives from: a name, a kind and validated params."""

from __future__ import annotations

from typing import Any, ClassVar

from pydantic import BaseModel, ConfigDict, ValidationError

from seqlpd.errors import ConfigError, did_you_mean


class Params(BaseModel):
    """Base of every component's parameter schema. Unknown keys are rejected."""

    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)


class Component:
    """A registered, configurable piece of a pipeline.

    Subclasses set ``name`` (the registry name used in YAML ``type:``), ``kind`` (set by the
    kind's ABC) and ``Params`` (a :class:`Params` subclass). Keyword arguments to the
    constructor are validated against ``Params``; errors name the bad key and value.
    """

    name: ClassVar[str] = ""
    kind: ClassVar[str] = ""
    summary: ClassVar[str] = ""
    Params: ClassVar[type[Params]] = Params

    def __init__(self, **params: Any) -> None:
        self.params = validate_params(type(self), params)

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.params.model_dump().items())
        return f"{type(self).__name__}({args})"


def validate_params(cls: type[Component], params: dict[str, Any], *, prefix: str = "params",
                    file: str | None = None) -> Params:
    """Validate ``params`` for ``cls``, raising :class:`ConfigError` with the key path."""
    try:
        return cls.Params(**params)
    except ValidationError as exc:
        raise params_error(cls, exc, prefix=prefix, file=file) from exc


def params_error(cls: type[Component], exc: ValidationError, *, prefix: str,
                 file: str | None) -> ConfigError:
    """Turn the first pydantic error into a ConfigError naming key path, value and choices."""
    err = exc.errors()[0]
    loc = ".".join(str(p) for p in err["loc"])
    key = f"{prefix}.{loc}" if loc else prefix
    fields = list(cls.Params.model_fields)
    if err["type"] == "extra_forbidden":
        bad = str(err["loc"][-1])
        msg = (f"unknown parameter '{bad}' for {cls.kind} '{cls.name}'{did_you_mean(bad, fields)}; "
               f"valid parameters: {', '.join(fields) or '(none)'}")
    else:
        msg = f"{err['msg']} (got {err.get('input')!r}) for {cls.kind} '{cls.name}'"
    return ConfigError(msg, file=file, key=key)
