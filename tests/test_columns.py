"""The column-wise reductions give exactly the axis-0 reductions they replace."""

from __future__ import annotations

import numpy as np
import pytest

from seqlpd.core.columns import column_bounds, column_max, column_min


@pytest.mark.parametrize("dtype", [np.float32, np.float64, np.int64])
def test_equal_to_axis_zero_reductions(dtype: type) -> None:
    rng = np.random.default_rng(0)
    pts = (rng.normal(size=(1000, 4)) * 50).astype(dtype)
    for got, want in ((column_min(pts), pts.min(axis=0)), (column_max(pts), pts.max(axis=0))):
        assert got.dtype == want.dtype
        np.testing.assert_array_equal(got, want)
    lo, hi = column_bounds(pts[:, :3])
    np.testing.assert_array_equal(lo, pts[:, :3].min(axis=0))
    np.testing.assert_array_equal(hi, pts[:, :3].max(axis=0))


def test_an_empty_array_is_an_error_as_in_numpy() -> None:
    with pytest.raises(ValueError):
        column_min(np.zeros((0, 3)))
