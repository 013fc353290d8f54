"""Entry point of the plugin: seqlpd calls these hooks to learn what this package provides."""

from __future__ import annotations

from seqlpd import hookimpl
from seqlpd.plugins.hookspecs import Register  # to move to `from seqlpd import` once exported


@hookimpl
def register_descriptors(register: Register) -> None:
    """Register the Scan Context descriptor as ``scancontext``."""
    from seqlpd_scancontext.descriptor import ScanContext

    register(ScanContext)


@hookimpl
def register_matchers(register: Register) -> None:
    """Register the Scan Context matcher as ``scancontext``."""
    from seqlpd_scancontext.matcher import ScanContextMatcher

    register(ScanContextMatcher)
