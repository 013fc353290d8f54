"""Default plugin registering the built-in matchers."""

from __future__ import annotations

from seqlpd.plugins.hookspecs import Register, hookimpl


@hookimpl
def register_matchers(register: Register) -> None:
    """Register the single-frame, SeqSLAM and Scan Context matchers."""
    from seqlpd.matching.scancontext import ScanContextMatcher
    from seqlpd.matching.seqslam import SeqSLAM
    from seqlpd.matching.single_frame import SingleFrame

    register(SingleFrame)
    register(SeqSLAM)
    register(ScanContextMatcher)
