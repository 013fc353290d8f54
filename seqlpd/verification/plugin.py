"""Default plugin registering the built-in verifiers."""

from __future__ import annotations

from seqlpd.plugins.hookspecs import Register, hookimpl


@hookimpl
def register_verifiers(register: Register) -> None:
    """Register the no-op verifier and the small_gicp verifier (imported lazily)."""
    from seqlpd.verification.gicp import GICPVerifier
    from seqlpd.verification.noop import NoVerification

    register(NoVerification)
    register(GICPVerifier)
