"""Default plugin registering the built-in descriptor extractors."""

from __future__ import annotations

from seqlpd.plugins.hookspecs import Register, hookimpl


@hookimpl
def register_descriptors(register: Register) -> None:
    """Register M2DP, Scan Context, BEV and precomputed descriptors, and the learned ones
    (whose torch import is deferred)."""
    from seqlpd.descriptors.bev_polar import BEVPolar
    from seqlpd.descriptors.learned import (
        LPDLightDescriptor,
        LPDNetDescriptor,
        PointNetVLADDescriptor,
    )
    from seqlpd.descriptors.m2dp import M2DP
    from seqlpd.descriptors.precomputed import Precomputed
    from seqlpd.descriptors.scancontext import ScanContext

    register(M2DP)
    register(ScanContext)
    register(BEVPolar)
    register(Precomputed)
    register(PointNetVLADDescriptor)
    register(LPDLightDescriptor)
    register(LPDNetDescriptor)
