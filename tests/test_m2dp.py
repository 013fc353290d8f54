"""M2DP: agreement with a slow reference on real KITTI scans, conventions, invariances, errors."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from seqlpd.descriptors.m2dp import (
    M2DP,
    bin_edges,
    descriptor_from_signatures,
    exact_bins,
    fast_bins,
    pca_axes,
    signature_matrix,
)
from seqlpd.errors import ConfigError, InputError
from seqlpd.plugins.registry import build

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
SCANS = DATA / "kitti_scans" / "sequences"

_spec = importlib.util.spec_from_file_location(
    "m2dp_reference", Path(__file__).resolve().parent / "reference" / "m2dp_reference.py")
assert _spec is not None and _spec.loader is not None
ref = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(ref)


def kitti_scan(seq: str, frame: int, n_points: int | None = None) -> np.ndarray:
    """A real KITTI Velodyne scan (x, y, z, reflectance), optionally cut to ``n_points``."""
    path = SCANS / seq / "velodyne" / f"{frame:06d}.bin"
    if not path.exists():
        pytest.skip(f"real KITTI scan not found: {path}")
    pts = np.fromfile(path, dtype=np.float32).reshape(-1, 4)
    if n_points is not None:
        pts = pts[np.random.default_rng(frame).choice(len(pts), n_points, replace=False)]
    return pts


def yaw(points: np.ndarray, angle: float) -> np.ndarray:
    """``points`` rotated by ``angle`` about z (float64)."""
    c, s = math.cos(angle), math.sin(angle)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return points[:, :3].astype(np.float64) @ rot.T


def test_registered_with_paper_defaults() -> None:
    m2dp = build("descriptor", "m2dp")
    assert isinstance(m2dp, M2DP)
    assert m2dp.params.model_dump() == {"p": 4, "q": 16, "t": 16, "l": 8, "sign_rule": "matlab"}
    assert m2dp.dim == 192
    assert build("descriptor", "m2dp", p=2, q=3, t=4, l=5).dim == 2 * 3 + 4 * 5


@pytest.mark.parametrize(("params", "key"), [
    ({"p": 0}, "params.p"), ({"l": -1}, "params.l"), ({"t": 2.5}, "params.t"),
    ({"sign_rule": "yaw"}, "params.sign_rule"), ({"azimuths": 4}, "params.azimuths"),
    ({"t": 64}, "params.t"), ({"l": 33}, "params.l"),
])
def test_bad_params_name_the_key(params: dict[str, object], key: str) -> None:
    with pytest.raises(ConfigError) as err:
        build("descriptor", "m2dp", **params)
    assert err.value.key == key
    if "azimuths" in params:
        assert "valid parameters: p, q, t, l, sign_rule" in str(err.value)
    else:
        assert str(next(iter(params.values()))) in str(err.value)


@pytest.mark.parametrize("sign_rule", ["matlab", "skew"])
def test_agrees_with_reference_on_real_kitti_cut(sign_rule: str) -> None:
    cloud = kitti_scan("00", 0, 4096)
    expected_sig = ref.reference_signature(cloud, sign_rule=sign_rule)
    got_sig = signature_matrix(cloud, sign_rule=sign_rule)  # type: ignore[arg-type]
    # Same counts in every bin, not merely close: the float32 fast path is exact.
    assert np.array_equal(got_sig, expected_sig)
    expected = ref.reference_descriptor(expected_sig)
    got = M2DP(sign_rule=sign_rule).describe([cloud])[0]
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-6)
    assert np.abs(expected).max() > 0.05  # a real descriptor, not a degenerate one


@pytest.mark.parametrize(("p", "q", "t", "l"), [(3, 5, 7, 5), (1, 1, 1, 1), (4, 8, 4, 8)])
def test_other_sizes_agree_with_reference(p: int, q: int, t: int, l: int) -> None:  # noqa: E741
    cloud = kitti_scan("05", 1, 1500)
    expected_sig = ref.reference_signature(cloud, p, q, t, l)
    assert np.array_equal(signature_matrix(cloud, p, q, t, l), expected_sig)
    got = M2DP(p=p, q=q, t=t, l=l).describe([cloud])[0]
    assert got.shape == (p * q + t * l,)
    np.testing.assert_allclose(got, ref.reference_descriptor(expected_sig), rtol=0, atol=1e-6)


def test_agrees_with_reference_on_larger_real_cut() -> None:
    cloud = kitti_scan("05", 7, 20_000)
    expected_sig = ref.reference_signature(cloud)
    assert np.array_equal(signature_matrix(cloud), expected_sig)
    np.testing.assert_allclose(M2DP().describe([cloud])[0],
                               ref.reference_descriptor(expected_sig), rtol=0, atol=1e-6)


@pytest.mark.slow
def test_agrees_with_reference_on_full_real_scan() -> None:
    cloud = kitti_scan("00", 3)
    assert len(cloud) > 100_000
    expected_sig = ref.reference_signature(cloud)
    assert np.array_equal(signature_matrix(cloud), expected_sig)
    np.testing.assert_allclose(M2DP().describe([cloud])[0],
                               ref.reference_descriptor(expected_sig), rtol=0, atol=1e-6)


def test_output_shape_dtype_and_determinism() -> None:
    clouds = [kitti_scan("00", i, 4096) for i in (0, 1, 2)]
    m2dp = M2DP()
    out = m2dp.describe(clouds)
    assert out.shape == (3, 192)
    assert out.dtype == np.float32
    assert np.array_equal(out, m2dp.describe(clouds))
    assert np.array_equal(out[1], m2dp.describe_one(clouds[1]))
    # reflectance is ignored; float64 xyz gives the same descriptor
    assert np.array_equal(out[2], m2dp.describe([clouds[2][:, :3].astype(np.float64)])[0])
    assert np.array_equal(m2dp.describe(np.stack(clouds)), out)
    assert not np.allclose(out[0], out[1])


def test_svd_sign_is_fixed_non_negative() -> None:
    cloud = kitti_scan("05", 0, 4096)
    sig = signature_matrix(cloud)
    desc = descriptor_from_signatures(sig[None])[0]
    u, _, vh = np.linalg.svd(sig)
    raw = np.concatenate([u[:, 0], vh[0]])  # whatever sign LAPACK chose
    assert np.allclose(desc, raw) or np.allclose(desc, -raw)
    assert desc.sum() > 0
    assert desc.min() > -1e-9  # Perron-Frobenius: A >= 0 has a non-negative leading pair
    np.testing.assert_allclose([np.linalg.norm(desc[:64]), np.linalg.norm(desc[64:])], 1.0)


def test_pca_axes_follow_matlab_sign_rule() -> None:
    cloud = kitti_scan("00", 5, 4096)[:, :3].astype(np.float64)
    centred = cloud - cloud.mean(axis=0)
    axes = pca_axes(centred)
    np.testing.assert_allclose(axes.T @ axes, np.eye(3), atol=1e-12)
    variances = np.var(centred @ axes, axis=0)
    assert variances[0] >= variances[1] >= variances[2]
    for k in range(3):
        assert axes[np.argmax(np.abs(axes[:, k])), k] > 0
    expected = np.array(ref.reference_pca_axes(cloud)).T
    np.testing.assert_allclose(axes, expected, atol=1e-9)


def test_translation_invariant_and_matlab_rule_breaks_under_reverse_yaw() -> None:
    cloud = kitti_scan("00", 4, 4096)[:, :3].astype(np.float64)
    m2dp = M2DP()
    base = m2dp.describe_one(cloud)
    moved = cloud + np.array([100.0, -50.0, 3.0])
    np.testing.assert_allclose(m2dp.describe_one(moved), base, atol=1e-5)
    # With MATLAB's axis signs a 180-degree yaw turns the PCA frame around: the known failure
    # on reverse revisits that sign_rule="skew" addresses.
    assert np.linalg.norm(m2dp.describe_one(yaw(cloud, math.pi)) - base) > 0.05


@pytest.mark.parametrize("angle", [math.pi, 0.7, -2.1])
def test_skew_rule_is_yaw_invariant(angle: float) -> None:
    cloud = kitti_scan("05", 3, 4096)[:, :3].astype(np.float64)
    m2dp = M2DP(sign_rule="skew")
    base = m2dp.describe_one(cloud)
    turned = yaw(cloud, angle) + np.array([5.0, 2.0, 0.0])
    np.testing.assert_allclose(m2dp.describe_one(turned), base, atol=2e-4)


def test_fast_bins_on_and_near_edges_follow_matlab_rule() -> None:
    t, l, max_rho = 16, 8, 50.0  # noqa: E741
    theta_edges, rho_edges = bin_edges(t, l, max_rho)
    angles = np.concatenate([theta_edges, theta_edges + 1e-12, theta_edges - 1e-12,
                             np.linspace(-math.pi, math.pi, 301)])
    radii = np.concatenate([rho_edges[1:-1], rho_edges[1:-1] * (1 + 1e-13),
                            rho_edges[1:-1] * (1 - 1e-13), [max_rho, 1e-9]])
    a, r = np.meshgrid(angles, radii)
    # plus the plane's origin (+0, +0), which atan2 puts at angle 0
    u = np.append((r * np.cos(a)).ravel(), 0.0)
    v = np.append((r * np.sin(a)).ravel(), 0.0)
    block = np.stack([u, v, np.zeros_like(u)], axis=1)
    to_u, to_v = np.array([[1.0], [0.0], [0.0]]), np.array([[0.0], [1.0], [0.0]])
    got = fast_bins(block, to_u, to_v, t, l, max_rho)
    expected = exact_bins(u, v, theta_edges, rho_edges)
    assert np.array_equal(got, expected)
    # the searchsorted rule is the reference's linear scan, on the same angles and radii
    # (math.atan2 and np.arctan2 may differ by an ulp, which matters exactly on an edge)
    slow = [ref.first_bin(float(rho), list(rho_edges)) * t
            + ref.first_bin(float(theta), list(theta_edges))
            for theta, rho in zip(np.arctan2(v, u), np.hypot(u, v), strict=True)]
    assert np.array_equal(expected, slow)
    assert len(set(slow)) == t * l  # every bin was exercised
    # the end of the range goes to the last bins, as in CountVote2D.c
    last = exact_bins(np.array([-max_rho]), np.array([0.0]), theta_edges, rho_edges)
    assert last[0] == (l - 1) * t + (t - 1)


def test_bad_clouds_are_rejected_with_reasons() -> None:
    m2dp = M2DP()
    with pytest.raises(InputError, match="coincide"):
        m2dp.describe([np.ones((10, 3))])
    with pytest.raises(InputError, match="at least 4"):
        m2dp.describe([np.random.default_rng(0).normal(size=(3, 3))])
    bad = np.random.default_rng(1).normal(size=(50, 3))
    bad[7, 1] = np.nan
    with pytest.raises(InputError, match="NaN"):
        m2dp.describe([bad])
    with pytest.raises(InputError, match="empty"):
        m2dp.describe([])


def test_deferred_float64_rebinning_is_flushed_exactly(monkeypatch: pytest.MonkeyPatch) -> None:
    """Pairs left to float64 are re-binned in batches; any batch size gives the same counts."""
    import seqlpd.descriptors.m2dp as m2dp_module

    cloud = kitti_scan("05", 7, 20_000)
    expected = signature_matrix(cloud)
    monkeypatch.setattr(m2dp_module, "_PENDING", 50)  # flush after nearly every block
    monkeypatch.setattr(m2dp_module, "_BLOCK", 700)  # blocks that do not divide the cloud
    got = signature_matrix(cloud)
    assert np.array_equal(got, expected)
    # every point lands in exactly one bin of every plane: no pair is lost in the trash bin
    np.testing.assert_allclose(got.sum(axis=1), 1.0, rtol=0, atol=1e-12)
    assert np.array_equal(got, ref.reference_signature(cloud[:, :3]))


def test_fast_bins_matches_exact_bins_on_real_projections() -> None:
    """The float32 block coder plus float64 repair equals float64 binning pair by pair."""
    cloud = kitti_scan("00", 2, 3000)[:, :3].astype(np.float64)
    centred = cloud - cloud.mean(axis=0)
    max_rho = float(np.sqrt(np.max(np.sum(centred**2, axis=1))))
    rng = np.random.default_rng(3)
    to_u, to_v = rng.normal(size=(3, 6)), rng.normal(size=(3, 6))
    norms = np.hypot(np.linalg.norm(to_u, axis=0), np.linalg.norm(to_v, axis=0))
    to_u, to_v = to_u / norms, to_v / norms  # keep every projection within max_rho
    t, l = 16, 8  # noqa: E741
    got = fast_bins(centred, to_u, to_v, t, l, max_rho)
    u, v = centred @ to_u, centred @ to_v
    expected = (exact_bins(u.ravel(), v.ravel(), *bin_edges(t, l, max_rho))
                + np.tile(np.arange(6) * (t * l), len(centred)))
    assert np.array_equal(got, expected)
