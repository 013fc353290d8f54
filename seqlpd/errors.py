"""Exceptions raised by seqlpd, and the "did you mean" helper used in their messages."""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from typing import Any

import numpy as np


class SeqlpdError(Exception):
    """Base class of every error seqlpd raises on purpose."""


class ConfigError(SeqlpdError, ValueError):
    """A configuration (YAML or keyword parameters) is invalid.

    The message names the file (when known), the key path and the bad value.
    """

    def __init__(self, message: str, *, file: str | None = None, key: str | None = None) -> None:
        self.file = file
        self.key = key
        prefix = ""
        if file:
            prefix += f"{file}: "
        if key:
            prefix += f"{key}: "
        super().__init__(prefix + message)


class DataError(SeqlpdError, ValueError):
    """Input data (a scan, a poses file, a pickle...) is unreadable or inconsistent."""


class InputError(SeqlpdError, ValueError):
    """An array handed to a component has the wrong shape, dtype or non-finite values."""


class ComponentError(SeqlpdError, RuntimeError):
    """A component (built-in or plugin) raised while working on valid input; the message
    names it, and the component's own exception is chained as the cause."""


class RegistryError(SeqlpdError, LookupError):
    """A component name is unknown, registered twice, or its plugin is broken."""


def did_you_mean(word: str, choices: Iterable[str]) -> str:
    """Return ``" (did you mean 'x'?)"`` for the closest choice, or an empty string."""
    close = difflib.get_close_matches(str(word), list(choices), n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""


def available(choices: Iterable[str]) -> str:
    """Format the sorted list of valid names for an error message."""
    names = sorted(choices)
    return "available: " + (", ".join(names) if names else "(none)")


def as_real_array(value: Any, what: str, dtype: Any = "float64") -> np.ndarray:
    """``value`` as an array of ``dtype`` when it holds real numbers (integers or floats);
    an :class:`InputError` naming ``what`` otherwise: complex numbers (whose imaginary part a
    cast would drop), booleans, strings, dates, objects or ragged nesting."""
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{what}: not an array of numbers ({type(value).__name__})") from exc
    if arr.dtype.kind not in "iuf":
        raise InputError(f"{what}: has dtype {arr.dtype}; expected real numbers (integers or "
                         f"floats)")
    return arr.astype(dtype, copy=False)
