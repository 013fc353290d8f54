"""Exact rescaling of coordinates for scale-invariant descriptors (M2DP).

Tiny coordinates (down to denormal floats) underflow in float32 work and in squared
distances, and huge ones overflow. Multiplying a cloud by a power of 4 is exact, and so are
the square roots of its squared radii (a power of 2 would not be: ``sqrt(2)`` rounds), so a
scale-invariant descriptor of the rescaled cloud is that of the cloud as given.
"""

from __future__ import annotations

import numpy as np

#: Largest magnitudes in this range are left alone: float32 binning and squares are safe there.
SAFE_RANGE = (2.0**-64, 2.0**64)


def unit_scaled(x: np.ndarray) -> np.ndarray:
    """``x`` times the power of 4 that brings its largest magnitude into [0.5, 2), when that
    magnitude lies outside :data:`SAFE_RANGE`; else ``x`` itself (all zeros stay zeros)."""
    top = float(np.max(np.abs(x), initial=0.0))
    if top == 0.0 or not np.isfinite(top) or SAFE_RANGE[0] <= top <= SAFE_RANGE[1]:
        return x
    return np.ldexp(x, -2 * (int(np.frexp(top)[1]) // 2))
