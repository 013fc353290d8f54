"""Scan Context's lateral variants: what they hold, what the distance does with them, and the
settings and matchers that refuse them."""

from __future__ import annotations

import numpy as np
import pytest

from seqlpd import ConfigError, InputError
from seqlpd.assembly import build_block
from seqlpd.descriptors.scancontext import ScanContext
from seqlpd.matching.scancontext import ScanContextMatcher


def street(seed: int = 0) -> np.ndarray:
    """A street seen from its middle: facades of random heights on both sides, poles, ground."""
    rng = np.random.default_rng(seed)
    xs = rng.uniform(-70, 70, 20000)
    side = rng.choice([-9.0, 9.0], xs.size) + rng.normal(0, 0.1, xs.size)
    height = rng.uniform(3, 15, 30)[((xs + 70) // 5).astype(int) % 30]
    facades = np.c_[xs, side, rng.uniform(0, 1, xs.size) * height]
    poles = np.repeat(rng.uniform([-60, -7], [60, 7], (25, 2)), 40, axis=0)
    poles = np.c_[poles, rng.uniform(0, 6, len(poles))]
    ground = np.c_[rng.uniform(-70, 70, (8000, 2)), np.zeros(8000)]
    return (np.r_[facades, poles, ground] - [0, 0, 2.0]).astype(np.float32)


def seen_from(cloud: np.ndarray, y: float, yaw_deg: float) -> np.ndarray:
    """The same points in the frame of a sensor at (0, y), turned by ``yaw_deg``."""
    a = np.deg2rad(yaw_deg)
    xyz = cloud - np.float32([0.0, y, 0.0])
    c, s = np.cos(a), np.sin(a)
    return np.c_[c * xyz[:, 0] + s * xyz[:, 1], -s * xyz[:, 0] + c * xyz[:, 1],
                 xyz[:, 2]].astype(np.float32)


def test_the_plain_matrix_comes_first_and_each_variant_is_the_shifted_scan() -> None:
    plain, lateral = ScanContext(), ScanContext(lateral_offsets=(-2.0, 2.0))
    cloud = street()
    d = lateral.describe([cloud])
    assert lateral.dim == 3 * plain.dim == d.shape[1]
    np.testing.assert_array_equal(d[:, :plain.dim], plain.describe([cloud]))
    np.testing.assert_array_equal(d[:, 2 * plain.dim:], plain.describe([seen_from(cloud, 2.0, 0)]))
    np.testing.assert_array_equal(lateral.key(d), plain.key(plain.describe([cloud])))


def test_the_other_lane_driven_the_other_way_is_near_only_with_the_variants() -> None:
    plain, lateral = ScanContext(), ScanContext(lateral_offsets=(-2.0, 2.0))
    world = street()
    mapped = world  # the map entry: the middle of the street
    query = seen_from(world, -2.0, 180.0)  # 2 m to the side, facing back
    other = street(seed=5)  # another street
    d_plain = plain.distance(plain.describe([mapped, other]), plain.describe([query]))[:, 0]
    d_lat = lateral.distance(lateral.describe([mapped, other]), lateral.describe([query]))[:, 0]
    assert d_lat[0] < 0.5 * d_plain[0], (d_lat, d_plain)  # the variant sees it from the lane
    assert d_lat[0] < d_lat[1]  # and it stays nearer than another street
    assert d_lat[1] <= d_plain[1] + 1e-6  # a minimum over more variants never grows


def test_relative_yaw_reads_the_plain_matrices() -> None:
    lateral = ScanContext(lateral_offsets=(1.5,))
    world = street()
    d = lateral.describe([world, seen_from(world, 0.0, 90.0)])
    yaw = lateral.relative_yaw(d[1], d[0])
    assert yaw is not None and abs(abs(np.degrees(yaw)) - 90.0) <= 6.0, yaw


@pytest.mark.parametrize("offsets, words", [
    ([0.0], "non-zero"), ([float("nan")], "finite"), ([2.0, 2.0], "must differ"),
    ([1.0] * 9, "at most 8")])
def test_bad_offsets_are_refused_by_name(offsets: list[float], words: str) -> None:
    with pytest.raises(ConfigError, match="lateral_offsets") as err:
        build_block("descriptor", {"type": "scancontext", "params": {"lateral_offsets": offsets}})
    assert words in str(err.value)


def test_the_scancontext_matcher_refuses_descriptors_with_variants() -> None:
    d = ScanContext(lateral_offsets=(-2.0, 2.0)).describe([street()])
    with pytest.raises(InputError, match="dimension 3600, this matcher needs 1200"):
        ScanContextMatcher().fit(d)
    from seqlpd.assembly import assemble

    cfg = {"name": "x", "descriptor": {"type": "scancontext",
                                       "params": {"lateral_offsets": [2.0]}},
           "matcher": {"type": "scancontext"}, "search": {"mode": "exhaustive"}}
    with pytest.raises(ConfigError, match=r"matcher.type.*takes 1200-d.*gives 2400-d"):
        assemble(cfg)
