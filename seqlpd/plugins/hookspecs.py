"""Hook specifications. Each component kind has one registration hook.

A hook receives ``register``, a callback taking a component class. Built-in components are
registered through these same hooks, by the default plugins in
:data:`seqlpd.plugins.manager.DEFAULT_PLUGINS`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pluggy

PROJECT = "seqlpd"
hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)

Register = Callable[[type[Any]], None]


@hookspec
def register_descriptors(register: Register) -> None:
    """Register descriptor extractors (subclasses of ``seqlpd.DescriptorExtractor``)."""


@hookspec
def register_clusterers(register: Register) -> None:
    """Register clusterers (subclasses of ``seqlpd.Clusterer``)."""


@hookspec
def register_matchers(register: Register) -> None:
    """Register matchers (subclasses of ``seqlpd.Matcher``)."""


@hookspec
def register_verifiers(register: Register) -> None:
    """Register geometric verifiers (subclasses of ``seqlpd.Verifier``)."""


@hookspec
def register_datasets(register: Register) -> None:
    """Register dataset readers (subclasses of ``seqlpd.Dataset``)."""


#: hook name -> the component kind it registers
HOOK_KINDS: dict[str, str] = {
    "register_descriptors": "descriptor",
    "register_clusterers": "clusterer",
    "register_matchers": "matcher",
    "register_verifiers": "verifier",
    "register_datasets": "dataset",
}
