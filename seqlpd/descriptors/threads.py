"""Thread-pool control for descriptor code that mixes NumPy/SciPy with torch.

On a 2-core machine a BLAS pool that spins after each small product competes with torch's
OpenMP pool (and with itself on a loaded machine): M2DP ran several times slower under load,
and so did a learned descriptor's per-scan ``describe`` (RANSAC ground removal, resampling
and local features in NumPy, then the network in torch) until NumPy's BLAS was held to one
thread (docs/benchmarks.md, online step).
"""

from __future__ import annotations

import functools
from contextlib import AbstractContextManager, nullcontext
from typing import Any


@functools.cache
def _blas_controller() -> Any:
    try:
        from threadpoolctl import ThreadpoolController  # ships with scikit-learn
    except ImportError:
        return None
    return ThreadpoolController()


def single_threaded_blas() -> AbstractContextManager[Any]:
    """Limit BLAS to one thread for the block: the small products of descriptor code only
    pay for multi-threading."""
    controller = _blas_controller()
    return nullcontext() if controller is None else controller.limit(limits=1, user_api="blas")
