"""PointNetVLAD / LPD-Light modules: sizes, shapes, invariances, chunked kNN."""

from __future__ import annotations

import pytest

torch = pytest.importorskip("torch")

from seqlpd.nn import LPDLight, NetVLAD, PointNetVLAD, TNet  # noqa: E402
from seqlpd.nn.checkpoint import build_model, count_parameters  # noqa: E402
from seqlpd.nn.graph import EdgeConv, gather_neighbours, knn_indices  # noqa: E402


def test_parameter_counts_match_the_original_models() -> None:
    # 19,784,393 = the TF model (BN in the T-Nets, none in the main convs); the PyTorch port's
    # 19,779,145 swaps those BN layers around. Both are "19.78 M".
    assert count_parameters(PointNetVLAD()) == 19_784_393
    assert count_parameters(build_model("lpd_light")) == 19_800_009
    assert count_parameters(build_model("lpd_net")) > count_parameters(build_model("lpd_light"))
    vlad = NetVLAD()
    assert vlad.hidden.shape == (65536, 256)


def test_tnet_starts_as_identity() -> None:
    t = TNet(3).eval()
    out = t(torch.randn(2, 3, 50))
    torch.testing.assert_close(out, torch.eye(3).expand(2, 3, 3))


@pytest.mark.parametrize("model,channels", [(PointNetVLAD(output_dim=64), 3),
                                            (LPDLight(output_dim=64), 7),
                                            (LPDLight(output_dim=64, cartesian=True), 7)])
def test_output_shape_norm_and_point_order_invariance(model: torch.nn.Module,
                                                      channels: int) -> None:
    model.eval()
    x = torch.randn(2, 256, channels)
    with torch.inference_mode():
        d = model(x)
        d_perm = model(x[:, torch.randperm(256)])
    assert d.shape == (2, 64)
    torch.testing.assert_close(d.norm(dim=1), torch.ones(2))
    torch.testing.assert_close(d, d_perm, atol=1e-4, rtol=1e-4)
    assert not torch.allclose(d[0], d[1])


def test_lpd_light_rejects_wrong_channels() -> None:
    with pytest.raises(ValueError, match="expects 7 input channels"):
        LPDLight()(torch.randn(1, 64, 3))


def test_chunked_knn_equals_full() -> None:
    x = torch.randn(3, 16, 300)
    full = torch.cdist(x.transpose(1, 2), x.transpose(1, 2)).topk(8, largest=False).indices
    chunked = knn_indices(x, 8, max_block=3 * 300 * 7)   # 7-row chunks
    d = torch.cdist(x.transpose(1, 2), x.transpose(1, 2))
    # Compare distances (ties may order differently).
    torch.testing.assert_close(d.gather(2, chunked).sort(2).values,
                               d.gather(2, full).sort(2).values)
    assert (chunked[:, :, 0] == torch.arange(300)).all()  # each point is its own nearest


def test_edgeconv_equals_explicit_edge_tensor() -> None:
    torch.manual_seed(0)
    conv = EdgeConv(5, 4).eval()
    x = torch.randn(2, 5, 30)
    idx = knn_indices(x, 6)
    xi = x.unsqueeze(3).expand(-1, -1, -1, 6)
    edge = torch.cat([xi, gather_neighbours(x, idx) - xi], dim=1)     # [x_i, x_j - x_i]
    ref = conv.act(conv.bn1(conv.conv1(edge)))
    ref = conv.act(conv.bn2(conv.conv2(ref))).amax(dim=3)
    torch.testing.assert_close(conv(x, idx), ref, atol=1e-5, rtol=1e-5)


def test_untrained_pointnetvlad_tells_clouds_apart_in_eval_mode() -> None:
    """With PyTorch's default init the main convs (no BatchNorm after them) shrink the signal
    while their biases stay, so every eval-mode descriptor nearly coincided (mean squared
    distance about 2e-5) and training first destroyed what little told them apart. The TF
    init (Glorot weights, zero biases) keeps them apart."""
    torch.manual_seed(0)
    net = PointNetVLAD().eval()
    clouds = torch.rand(8, 256, 3) * 2 - 1
    with torch.no_grad():
        d = net(clouds)
    sq = torch.cdist(d, d).pow(2)[~torch.eye(8, dtype=torch.bool)]
    assert float(sq.mean()) > 1e-3
    conv = net.mlp2[0]
    assert isinstance(conv, torch.nn.Conv1d) and float(conv.bias.abs().max()) == 0.0


def test_pointnetvlad_without_feature_transform_is_the_identity_transform() -> None:
    """``feature_transform=False`` skips the 64x64 transform: the same network as one whose
    transform is the identity it starts as, with the same state dict, which trains apart."""
    from seqlpd.nn.pointnetvlad import PointNetVLAD

    torch.manual_seed(0)
    full = PointNetVLAD().eval()
    fixed = PointNetVLAD(feature_transform=False).eval()
    fixed.load_state_dict(full.state_dict())
    x = torch.randn(2, 256, 3)
    with torch.no_grad():
        torch.testing.assert_close(fixed(x), full(x))
        moved = full(x)
        for m in (full, fixed):  # as training moves the T-Net's last layer
            m.feature_tnet.out.weight.add_(0.05)
        assert not torch.allclose(full(x), moved)
        torch.testing.assert_close(fixed(x), moved)
