"""Default plugin registering the built-in verifiers."""

from __future__ import annotations

from seqlpd.plugins.hookspecs import Register, hookimpl


@hookimpl
def register_verifiers(register: Register) -> None:
    """Register the no-op verifier."""
    from seqlpd.verification.noop import NoVerification

    register(NoVerification)
