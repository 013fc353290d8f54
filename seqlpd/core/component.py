"""The base every registered component derives from: a name, a kind and validated params.

``Component`` is generic in its parameter schema, so a component declares its schema once, in
its base class, and ``self.params.<field>`` type-checks::

    class MyParams(seqlpd.Params):
        bins: int = 32

    class MyDescriptor(seqlpd.DescriptorExtractor[MyParams]):
        name = "mine"            # Params = MyParams is filled in from the base

"""

from __future__ import annotations

import types
from typing import Any, ClassVar, Generic, TypeVar, Union, cast, get_args, get_origin

import numpy as np
from pydantic import BaseModel, ConfigDict, ValidationError, ValidationInfo, field_validator

from seqlpd.errors import ConfigError, did_you_mean


def _numbers_only(annotation: Any) -> bool:
    """Whether a field takes ints or floats (optionally None) but not booleans."""
    union = get_origin(annotation) in (Union, types.UnionType)
    args = get_args(annotation) if union else (annotation,)
    return any(a in (int, float) for a in args) and not any(a in (bool, Any) for a in args)


class NoBoolNumbers(BaseModel):
    """A schema whose int and float fields refuse booleans: pydantic alone reads ``ds: true``
    as 1 and ``radius: false`` as 0.0."""

    @field_validator("*", mode="before")
    @classmethod
    def _no_bool_numbers(cls, value: Any, info: ValidationInfo) -> Any:
        field = cls.model_fields.get(info.field_name or "")
        if isinstance(value, (bool, np.bool_)) and field and _numbers_only(field.annotation):
            raise ValueError(f"expected a number, not the boolean {value}")
        return value


class Params(NoBoolNumbers):
    """Base of every component's parameter schema. Unknown keys are rejected, and so are
    booleans given for numbers."""

    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)


P = TypeVar("P", bound=Params)


class Component(Generic[P]):
    """A registered, configurable piece of a pipeline.

    Subclasses set ``name`` (the registry name used in YAML ``type:``), ``kind`` (set by the
    kind's ABC) and their parameter schema, either as the generic argument
    (``Matcher[MyParams]``, preferred: it types ``self.params``) or as ``Params = MyParams``.
    Keyword arguments to the constructor are validated against the schema; errors name the
    bad key and value.
    """

    name: ClassVar[str] = ""
    kind: ClassVar[str] = ""
    summary: ClassVar[str] = ""
    Params: ClassVar[type[Params]] = Params
    params: P

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "Params" in cls.__dict__:
            return
        for base in getattr(cls, "__orig_bases__", ()):
            for arg in get_args(base):
                if isinstance(arg, type) and issubclass(arg, Params):
                    cls.Params = arg
                    return

    def __init__(self, **params: Any) -> None:
        self.params = cast(P, validate_params(type(self), params))

    @classmethod
    def info(cls) -> dict[str, Any]:
        """Cheap facts about the component class for ``seqlpd plugins`` (no heavy imports)."""
        return {}

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.params.model_dump().items())
        return f"{type(self).__name__}({args})"


def validate_params(cls: type[Component[Any]], params: dict[str, Any], *,
                    prefix: str = "params", file: str | None = None) -> Params:
    """Validate ``params`` for ``cls``, raising :class:`ConfigError` with the key path."""
    return validate_schema(cls.Params, params, what=f"{cls.kind} '{cls.name}'", prefix=prefix,
                           file=file)


def validate_schema(schema: type[Params], params: dict[str, Any], *, what: str,
                    prefix: str = "params", file: str | None = None) -> Params:
    """Validate ``params`` against ``schema``; ``what`` names the owner in the error."""
    try:
        return schema(**params)
    except ValidationError as exc:
        raise schema_error(schema, exc, what=what, prefix=prefix, file=file) from exc


def params_error(cls: type[Component[Any]], exc: ValidationError, *, prefix: str,
                 file: str | None) -> ConfigError:
    """Turn the first pydantic error into a ConfigError naming key path, value and choices."""
    return schema_error(cls.Params, exc, what=f"{cls.kind} '{cls.name}'", prefix=prefix,
                        file=file)


def schema_error(schema: type[Params], exc: ValidationError, *, what: str, prefix: str,
                 file: str | None) -> ConfigError:
    """The first pydantic error of ``schema`` as a ConfigError with the key path."""
    err = exc.errors()[0]
    loc = ".".join(str(p) for p in err["loc"])
    key = f"{prefix}.{loc}" if loc else prefix
    fields = list(schema.model_fields)
    if err["type"] == "extra_forbidden":
        bad = str(err["loc"][-1])
        msg = (f"unknown parameter '{bad}' for {what}{did_you_mean(bad, fields)}; "
               f"valid parameters: {', '.join(fields) or '(none)'}")
    else:
        msg = f"{err['msg']} (got {err.get('input')!r}) for {what}"
    return ConfigError(msg, file=file, key=key)
