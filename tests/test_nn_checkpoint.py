"""Checkpoints and the registered learned descriptors."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from seqlpd.errors import DataError, InputError  # noqa: E402
from seqlpd.nn.checkpoint import build_model, load_checkpoint, save_checkpoint  # noqa: E402
from seqlpd.plugins.registry import build  # noqa: E402

SMALL = {"output_dim": 16, "clusters": 4}


@pytest.mark.parametrize("suffix", [".pt", ".safetensors"])
def test_round_trip_and_weights_only(tmp_path: Path, suffix: str) -> None:
    if suffix == ".safetensors":
        pytest.importorskip("safetensors")
    m = build_model("lpd_light", **SMALL).eval()
    path = save_checkpoint(tmp_path / f"m{suffix}", m, "lpd_light", SMALL,
                           config={"epochs": 1}, metrics={"recall@1": 50.0})
    if suffix == ".pt":
        raw = torch.load(path, weights_only=True)
        assert raw["architecture"] == "lpd_light" and raw["arch_params"] == SMALL
    ck = load_checkpoint(path, architecture="lpd_light", output_dim=16)
    assert ck.metrics == {"recall@1": 50.0} and ck.config == {"epochs": 1}
    x = torch.randn(2, 64, 7)
    with torch.inference_mode():
        torch.testing.assert_close(ck.model().eval()(x), m(x))


def test_half_precision_halves_the_file(tmp_path: Path) -> None:
    m = build_model("pointnetvlad", **SMALL)
    full = save_checkpoint(tmp_path / "f.pt", m, "pointnetvlad", SMALL)
    half = save_checkpoint(tmp_path / "h.pt", m, "pointnetvlad", SMALL, half=True)
    assert half.stat().st_size < 0.6 * full.stat().st_size
    assert load_checkpoint(half).model() is not None


def test_mismatches_and_truncation_are_clear(tmp_path: Path) -> None:
    m = build_model("pointnetvlad", **SMALL)
    path = save_checkpoint(tmp_path / "p.pt", m, "pointnetvlad", SMALL)
    with pytest.raises(DataError, match="holds a 'pointnetvlad' model, not 'lpd_light'"):
        load_checkpoint(path, architecture="lpd_light")
    with pytest.raises(DataError, match="gives 16-d descriptors but output_dim=256"):
        load_checkpoint(path, output_dim=256)
    cut = tmp_path / "cut.pt"
    cut.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    with pytest.raises(DataError, match="truncated"):
        load_checkpoint(cut)
    with pytest.raises(DataError, match="does not exist"):
        load_checkpoint(tmp_path / "none.pt")
    with pytest.raises(DataError, match="lpd_light"):
        build("descriptor", "lpd_light", weights=str(path), output_dim=16).describe(
            [np.random.default_rng(0).normal(size=(100, 3))])


def test_descriptor_module_does_not_import_torch() -> None:
    import subprocess

    code = ("import sys, seqlpd.descriptors.learned, seqlpd.descriptors.plugin; "
            "print('torch' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "False"


def test_registered_descriptors_describe_batches() -> None:
    rng = np.random.default_rng(0)
    clouds = [rng.normal(size=(700, 3)) * 10, rng.normal(size=(500, 3)) * 10]
    for name in ("pointnetvlad", "lpd_light", "lpd_net"):
        d = build("descriptor", name, weights=None, num_points=256, output_dim=32, device="cpu",
                  batch_size=1)
        out = d.describe(clouds)
        assert out.shape == (2, 32)
        np.testing.assert_allclose(np.linalg.norm(out, axis=1), 1.0, rtol=1e-5)
        # Batching does not change the result (eval-mode BN).
        d8 = build("descriptor", name, weights=None, num_points=256, output_dim=32,
                   device="cpu", batch_size=8)
        np.testing.assert_allclose(d8.describe(clouds), out, atol=1e-5)


def test_descriptor_bad_input() -> None:
    d = build("descriptor", "lpd_light", weights=None, num_points=256, output_dim=16,
              resample=False)
    with pytest.raises(InputError, match="has 300 points, the network takes 256"):
        d.describe([np.random.default_rng(0).normal(size=(300, 3))])
    bad = np.random.default_rng(0).normal(size=(300, 3))
    bad[0, 0] = np.inf
    with pytest.raises(InputError, match="NaN or inf"):
        d.describe([bad])
    with pytest.raises(DataError, match="no such file"):
        build("descriptor", "pointnetvlad", weights="/nope.pt").describe([bad[1:]])


def test_descriptor_takes_the_training_size_from_the_checkpoint(tmp_path: Path) -> None:
    m = build_model("lpd_light", **SMALL).eval()
    path = save_checkpoint(tmp_path / "m.pt", m, "lpd_light", SMALL,
                           config={"data": {"num_points": 96}})
    d = build("descriptor", "lpd_light", weights=str(path), output_dim=16, device="cpu")
    assert d.input_points == 96
    assert build("descriptor", "lpd_light", weights=str(path), output_dim=16,
                 num_points=128).input_points == 128
    assert build("descriptor", "lpd_light", weights=None, output_dim=16).input_points == 4096
    # Ground removal drops the floor before resampling, as the training submaps were made.
    rng = np.random.default_rng(0)
    floor = np.c_[rng.uniform(-20, 20, (3000, 2)), rng.normal(0, 0.02, 3000)]
    poles = np.concatenate([np.c_[rng.normal(x, 0.2, 300), rng.normal(y, 0.2, 300),
                                  rng.uniform(0.3, 5, 300)]
                            for x, y in ((3, 4), (-6, 2), (5, -7), (-2, -8))])
    cloud = np.concatenate([floor, poles])
    g = build("descriptor", "lpd_light", weights=str(path), output_dim=16, remove_ground=True)

    def low_share(x: np.ndarray) -> float:
        z = x[:, 2]
        return float(np.mean(z < z.min() + 0.05 * np.ptp(z)))

    assert g.prepare(cloud).shape == (96, 7)
    assert low_share(g.prepare(cloud)) < 0.15 < 0.5 < low_share(d.prepare(cloud))


def test_descriptor_takes_the_canonical_heading_from_the_checkpoint(tmp_path: Path) -> None:
    m = build_model("pointnetvlad", **SMALL).eval()
    plain = save_checkpoint(tmp_path / "a.pt", m, "pointnetvlad", SMALL,
                            config={"data": {"num_points": 64}})
    turned = save_checkpoint(tmp_path / "b.pt", m, "pointnetvlad", SMALL,
                             config={"data": {"num_points": 64, "canonical_yaw": True}})
    rng = np.random.default_rng(1)
    cloud = rng.normal(size=(64, 3)) * [4.0, 1.5, 1.0]
    cloud[:, 0] += np.abs(rng.normal(size=64)) * 2.0          # skewed along its main axis
    reverse = cloud * [-1.0, -1.0, 1.0]                        # the same place, driven back
    a = build("descriptor", "pointnetvlad", weights=str(plain), output_dim=16, device="cpu")
    b = build("descriptor", "pointnetvlad", weights=str(turned), output_dim=16, device="cpu")
    np.testing.assert_allclose(b.prepare(cloud), b.prepare(reverse), atol=1e-5)
    assert not np.allclose(a.prepare(cloud), a.prepare(reverse), atol=1e-3)
    np.testing.assert_allclose(b.describe([cloud, reverse])[0], b.describe([reverse])[0],
                               atol=1e-5)
    off = build("descriptor", "pointnetvlad", weights=str(turned), output_dim=16,
                canonical_yaw=False)
    assert not np.allclose(off.prepare(cloud), off.prepare(reverse), atol=1e-3)


def test_shipped_weights_match_their_manifest() -> None:
    import hashlib

    from seqlpd.descriptors.learned import WEIGHTS_DIR, shipped_weights

    shipped = shipped_weights()
    if not shipped:
        pytest.skip(f"no weights shipped under {WEIGHTS_DIR}")
    for name, entry in shipped.items():
        f = WEIGHTS_DIR / entry["file"]
        assert f.stat().st_size < 42e6, f"{f} is over the ~40 MB limit"
        assert hashlib.sha256(f.read_bytes()).hexdigest() == entry["sha256"]
        ck = load_checkpoint(f, architecture=name)
        assert all(v.dtype == torch.float16 for v in ck.state_dict.values()
                   if v.is_floating_point())
        held = entry["metrics"]["held_out"]
        # Only shipped because it beats the untrained network on unseen worlds.
        assert held["trained"]["recall@1"] >= held["untrained"]["recall@1"] + 5.0
        assert "not the paper's" in entry["recipe"].lower()
