"""Tests of the height rings plugin: exact cells, rotation invariance, registration,
conformance and the example config."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from seqlpd_heightrings import HeightRings

from seqlpd import ConfigError, InputError


def slow_height_rings(cloud: np.ndarray, rings: int, bins: int, max_range: float,
                      max_height: float, h: float) -> np.ndarray:
    """Independent per-point loop, written from the module's description."""
    out = np.zeros((rings, bins))
    for x, y, z in cloud[:, :3].astype(np.float64):
        i = int(np.floor(np.hypot(x, y) / (max_range / rings)))
        j = int(np.floor((z + h) / (max_height / bins)))
        if i < rings and 0 <= j < bins:
            out[i, j] += 1
    return (out / len(cloud)).ravel()


def cloud(seed: int, n: int = 3000) -> np.ndarray:
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-70, 70, (n, 2))
    z = rng.uniform(-3, 9, (n, 1))
    return np.hstack([xy, z]).astype(np.float32)


def test_cells_match_a_per_point_loop() -> None:
    d = HeightRings(num_rings=7, num_bins=5, max_range=50.0, max_height=6.0, sensor_height=1.5)
    c = cloud(0)
    got = d.describe([c])[0]
    want = slow_height_rings(c, 7, 5, 50.0, 6.0, 1.5)
    np.testing.assert_allclose(got, want, atol=1e-7)
    assert 0 < got.sum() < 1  # some points lie outside the rings or the heights


def test_turning_the_sensor_changes_nothing() -> None:
    d = HeightRings()
    c = cloud(1)
    a = np.deg2rad(73.0)
    rot = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    turned = (c.astype(np.float64) @ rot.T).astype(np.float32)
    np.testing.assert_allclose(d.describe([c])[0], d.describe([turned])[0], atol=2e-3)
    assert np.abs(d.describe([c])[0] - d.describe([cloud(2)])[0]).sum() > 0.05


def test_bad_inputs_are_named() -> None:
    with pytest.raises(ConfigError, match="num_rings"):
        HeightRings(num_rings=0)
    with pytest.raises(ConfigError, match="100000 cells"):
        HeightRings(num_rings=1000, num_bins=1000)
    with pytest.raises(InputError, match="NaN"):
        HeightRings().describe([np.full((10, 3), np.nan, dtype=np.float32)])


def test_registered_through_the_entry_point() -> None:
    from seqlpd import get_registry

    spec = get_registry(reload=True).get("descriptor", "height_rings")
    assert spec.cls is HeightRings and spec.distribution == "seqlpd-heightrings"


def test_passes_the_conformance_kit() -> None:
    from seqlpd.testing import assert_conforms

    results = assert_conforms(HeightRings)
    assert {r.status for r in results} <= {"pass", "info", "skip"}


CONFIG = Path(__file__).resolve().parents[1] / "configs" / "demo_heightrings.yaml"


def test_example_pipeline_config_validates_with_the_plugin_component() -> None:
    from seqlpd import load_config

    _, resolved = load_config(CONFIG)
    assert resolved["descriptor"]["type"] == "height_rings"
    assert resolved["dataset"]["type"] == "sim"  # inherited from the built-in configs
