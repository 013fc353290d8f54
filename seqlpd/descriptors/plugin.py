"""Default plugin registering the built-in descriptor extractors."""

from __future__ import annotations

from seqlpd.plugins.hookspecs import Register, hookimpl


@hookimpl
def register_descriptors(register: Register) -> None:
    """Register M2DP and the learned descriptors (whose torch import is deferred)."""
    from seqlpd.descriptors.bev_polar import BEVPolar
    from seqlpd.descriptors.learned import (
        LPDLightDescriptor,
        LPDNetDescriptor,
        PointNetVLADDescriptor,
    )
    from seqlpd.descriptors.m2dp import M2DP
    from seqlpd.descriptors.precomputed import Precomputed

    register(M2DP)
    register(BEVPolar)
    register(Precomputed)
    register(PointNetVLADDescriptor)
    register(LPDLightDescriptor)
    register(LPDNetDescriptor)
