"""Scan Context (Kim and Kim, IROS 2018) for seqlpd: a descriptor and a matcher.

Installing this distribution is enough: seqlpd finds it through the ``seqlpd`` entry-point
group and registers ``scancontext`` as both a descriptor and a matcher.
"""

from seqlpd_scancontext.descriptor import ScanContext, ring_keys, scan_context_matrices
from seqlpd_scancontext.matcher import ScanContextMatcher, scan_context_distance

__version__ = "0.1.0"

__all__ = ["ScanContext", "ScanContextMatcher", "ring_keys", "scan_context_distance",
           "scan_context_matrices"]
