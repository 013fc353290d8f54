"""Folding BatchNorm into the layers before it leaves every network's output unchanged."""

from __future__ import annotations

import copy

import pytest

torch = pytest.importorskip("torch")

from seqlpd.errors import InputError  # noqa: E402
from seqlpd.nn.checkpoint import build_model  # noqa: E402
from seqlpd.nn.fold import fold_batchnorm  # noqa: E402
from seqlpd.training.trainer import FEATURES  # noqa: E402


@pytest.mark.parametrize("architecture", sorted(FEATURES))
def test_folded_network_computes_the_same_descriptors(architecture: str) -> None:
    torch.manual_seed(0)
    model = build_model(architecture, output_dim=32)
    norms = [m for m in model.modules() if isinstance(m, torch.nn.modules.batchnorm._BatchNorm)]
    for m in norms:  # statistics and affine terms far from the identity
        m.running_mean.uniform_(-1, 1)
        m.running_var.uniform_(0.5, 2.0)
        with torch.no_grad():
            m.weight.uniform_(0.5, 1.5)
            m.bias.uniform_(-0.5, 0.5)
    model.eval()
    x = torch.randn(3, 256, 3 + len(FEATURES[architecture]))
    folded = fold_batchnorm(copy.deepcopy(model))
    left = [m for m in folded.modules() if isinstance(m, torch.nn.modules.batchnorm._BatchNorm)]
    assert len(left) < len(norms), "nothing was folded"
    with torch.inference_mode():
        torch.testing.assert_close(folded(x), model(x), rtol=1e-4, atol=1e-5)


def test_a_training_model_is_refused() -> None:
    with pytest.raises(InputError, match="eval mode"):
        fold_batchnorm(build_model("lpd_light", output_dim=16).train())
