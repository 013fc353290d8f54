"""Which optional backends import, for ``seqlpd --version``."""

from __future__ import annotations

import importlib.util
from importlib import metadata

OPTIONAL_BACKENDS: tuple[tuple[str, str], ...] = (
    ("torch", "torch"),
    ("small_gicp", "small_gicp"),
    ("kiss_icp", "kiss-icp"),
    ("map_closures", "map-closures"),
    ("ray", "ray"),
    ("matplotlib", "matplotlib"),
    ("sklearn", "scikit-learn"),
    ("safetensors", "safetensors"),
)


def backend_report() -> dict[str, str]:
    """Map each optional backend to its installed version or ``"not installed"``.

    Uses package metadata and ``find_spec`` rather than importing, so it stays fast.
    """
    out: dict[str, str] = {}
    for module, dist in OPTIONAL_BACKENDS:
        if importlib.util.find_spec(module) is None:
            out[module] = "not installed"
            continue
        try:
            out[module] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[module] = "installed (version unknown)"
    return out
