"""Entry point of the plugin: seqlpd calls these hooks to learn what this package provides."""

from __future__ import annotations

from seqlpd import hookimpl
from seqlpd.plugins.hookspecs import Register  # to move to `from seqlpd import` once exported


@hookimpl
def register_descriptors(register: Register) -> None:
    """Register the height rings descriptor as ``height_rings``."""
    from seqlpd_heightrings.descriptor import HeightRings

    register(HeightRings)
