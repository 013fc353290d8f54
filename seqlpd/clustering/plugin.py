"""Default plugin registering the built-in clusterers."""

from __future__ import annotations

from seqlpd.plugins.hookspecs import Register, hookimpl


@hookimpl
def register_clusterers(register: Register) -> None:
    """Register K-means++/elbow and canopy."""
    from seqlpd.clustering.canopy import Canopy
    from seqlpd.clustering.kmeans_elbow import KMeansElbow

    register(KMeansElbow)
    register(Canopy)
