"""Fake plugins and entry points shared by the plugin tests."""

from __future__ import annotations

import types
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from seqlpd.core import DescriptorExtractor, Params
from seqlpd.plugins.hookspecs import Register, hookimpl


class TinyParams(Params):
    """Parameters of the fake descriptor."""

    bins: int = 8


class Histogram(DescriptorExtractor[TinyParams]):
    """Range histogram: a small, well-behaved descriptor."""

    name: ClassVar[str] = "fake_hist"

    @property
    def dim(self) -> int:
        return int(self.params.bins)

    def _describe(self, clouds: list[np.ndarray]) -> np.ndarray:
        bins = self.params.bins
        out = [np.histogram(np.linalg.norm(c[:, :3], axis=1), bins=bins, range=(0, 50))[0]
               for c in clouds]
        return np.asarray(out, dtype=np.float32) / np.array([[len(c)] for c in clouds])


class WrongShape(Histogram):
    """Returns one value too many: must fail conformance saying what was expected."""

    name: ClassVar[str] = "fake_wrong_shape"

    def _describe(self, clouds: list[np.ndarray]) -> np.ndarray:
        return np.zeros((len(clouds), self.dim + 1), dtype=np.float32)


def plugin_module(name: str, *classes: type) -> types.ModuleType:
    """A module-like plugin object whose register_descriptors hook registers ``classes``."""
    mod = types.ModuleType(name)

    @hookimpl
    def register_descriptors(register: Register) -> None:
        for cls in classes:
            register(cls)

    mod.register_descriptors = register_descriptors  # type: ignore[attr-defined]
    return mod


@dataclass
class FakeDist:
    """Stands in for importlib.metadata.Distribution."""

    name: str
    version: str = "1.0"


@dataclass
class FakeEntryPoint:
    """Stands in for importlib.metadata.EntryPoint."""

    name: str
    target: Any
    dist: FakeDist

    def load(self) -> Any:
        if isinstance(self.target, BaseException):
            raise self.target
        return self.target
