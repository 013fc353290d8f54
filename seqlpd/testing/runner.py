"""Run the conformance checks on a component class, an instance, or a registered name."""

from __future__ import annotations

import logging
from collections.abc import Iterable
from typing import Any

from seqlpd.core import Clusterer, Component, Dataset, DescriptorExtractor, Matcher, Verifier
from seqlpd.errors import ConfigError
from seqlpd.testing.descriptor_checks import descriptor_checks
from seqlpd.testing.results import CheckResult, Status, failures, format_results
from seqlpd.testing.search_checks import (
    clusterer_checks,
    dataset_checks,
    matcher_checks,
    verifier_checks,
)

logger = logging.getLogger(__name__)


def _label(obj: Any) -> str:
    return getattr(obj, "name", "") or getattr(obj, "__name__", type(obj).__name__)


def _instance(obj: type[Component[Any]] | Component[Any], params: dict[str, Any]
              ) -> tuple[Any, CheckResult | None]:
    """Build ``obj`` if it is a class; a skip (missing required params) or failure otherwise."""
    if not isinstance(obj, type):
        return obj, None
    try:
        return obj(**params), None
    except ConfigError as exc:
        schema = obj.Params
        required = [k for k, f in schema.model_fields.items()
                    if f.is_required() and k not in params]
        status: Status = "skip" if required else "fail"
        why = f"needs parameters {required}; pass them to run the checks" if required else str(exc)
        return None, CheckResult(_label(obj), "construct", status, why)
    except Exception as exc:  # a constructor that crashes with its defaults is non-conforming
        logger.debug("constructing %s crashed", _label(obj), exc_info=True)
        return None, CheckResult(_label(obj), "construct", "fail",
                                 f"crashed with {type(exc).__name__}: {exc}")


def _factory(obj: Any, params: dict[str, Any]) -> Any:
    cls = obj if isinstance(obj, type) else type(obj)
    base = dict(params) if isinstance(obj, type) else obj.params.model_dump()
    return lambda **over: cls(**{**base, **over})


def check_descriptor(obj: type[DescriptorExtractor] | DescriptorExtractor,
                     **params: Any) -> list[CheckResult]:
    """Descriptor checks: shape/dtype, determinism, batch, point order, invariances, edge cases."""
    inst, err = _instance(obj, params)
    return [err] if err else descriptor_checks(inst, _factory(obj, params))


def check_clusterer(obj: type[Clusterer] | Clusterer, **params: Any) -> list[CheckResult]:
    """Clusterer checks: every point labelled, super keyframes are members, empty input."""
    inst, err = _instance(obj, params)
    return [err] if err else clusterer_checks(inst)


def check_matcher(obj: type[Matcher] | Matcher, **params: Any) -> list[CheckResult]:
    """Matcher checks: sorted candidates, recent frames excluded, empty database handled."""
    inst, err = _instance(obj, params)
    return [err] if err else matcher_checks(inst, _factory(obj, params))


def check_dataset(obj: type[Dataset] | Dataset, **params: Any) -> list[CheckResult]:
    """Dataset checks (optional): well-formed frames, poses and timestamps."""
    inst, err = _instance(obj, params)
    return [err] if err else dataset_checks(inst)


def check_verifier(obj: type[Verifier] | Verifier, **params: Any) -> list[CheckResult]:
    """Verifier checks: a scan registered onto itself is accepted."""
    inst, err = _instance(obj, params)
    return [err] if err else verifier_checks(inst)


_BY_BASE: tuple[tuple[type[Component], Any], ...] = (
    (DescriptorExtractor, check_descriptor), (Clusterer, check_clusterer),
    (Matcher, check_matcher), (Dataset, check_dataset), (Verifier, check_verifier))


def check_component(obj: type[Component] | Component, **params: Any) -> list[CheckResult]:
    """Run the checks that fit ``obj``'s kind (a component class or instance)."""
    cls = obj if isinstance(obj, type) else type(obj)
    for base, fn in _BY_BASE:
        if issubclass(cls, base):
            result: list[CheckResult] = fn(obj, **params)
            return result
    raise TypeError(f"{cls.__name__} is not a seqlpd component (expected a subclass of one of "
                    f"{', '.join(b.__name__ for b, _ in _BY_BASE)})")


def check_registered(kind: str, name: str, **params: Any) -> list[CheckResult]:
    """Run the checks on the registered component ``kind``/``name``."""
    from seqlpd.plugins.registry import get_registry

    return check_component(get_registry().get(kind, name).cls, **params)


def registered_components(kinds: Iterable[str] | None = None) -> list[tuple[str, str]]:
    """``(kind, name)`` of every registered component, for ``pytest.mark.parametrize``."""
    from seqlpd.plugins.registry import get_registry

    wanted = set(kinds) if kinds is not None else None
    return sorted(k for k in get_registry().specs if wanted is None or k[0] in wanted)


def assert_conforms(obj: type[Component] | Component, **params: Any) -> list[CheckResult]:
    """Run :func:`check_component` and raise AssertionError listing every failed check."""
    results = check_component(obj, **params)
    bad = failures(results)
    if bad:
        raise AssertionError(f"{len(bad)} conformance check(s) failed for {_label(obj)}:\n"
                             + format_results(bad))
    return results
