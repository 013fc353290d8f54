"""Speed of the local features and the learned descriptors on 4096-point clouds.

Prints medians in ms. Local features are compared with a per-point Python loop measured in
the same run (the structure of LPD-Net's prepare_data.py); the networks with the
PointNetVLAD PyTorch port's 110-140 ms per cloud measured on this kind of machine (that
port needs a patch on current torch, so it is not re-run here).
Usage: python benchmarks/bench_learned.py [--repeats N]
"""

from __future__ import annotations

import argparse
import os
import sys
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from seqlpd.descriptors.local_features import LPD_NET_FEATURES, local_features

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _common


def loop_features(pts: np.ndarray, k: int = 20) -> np.ndarray:
    """Per-point loop over neighbourhoods, as the reference code is written."""
    _, idx = cKDTree(pts).query(pts, k=k)
    out = np.empty((len(pts), 4))
    for i, nb in enumerate(idx):
        p = pts[nb]
        cov = np.cov(p.T)
        mu = np.linalg.eigvalsh(cov[:2, :2])[::-1]
        z = p[:, 2] - p[:, 2].min()
        out[i] = z.max(), z.var(), mu.sum(), mu[1] / mu[0]
    return out


def main(argv: list[str] | None = None) -> None:
    """Time local features, M2DP and the networks; print a table (writes no files)."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=15)
    _common.add_setup_only(ap)
    args = ap.parse_args(argv)
    if args.setup_only:
        return
    import torch

    from seqlpd.nn.checkpoint import build_model

    torch.set_num_threads(os.cpu_count() or 1)
    print(f"machine: {os.cpu_count()} CPUs, torch {torch.__version__}, "
          f"{torch.get_num_threads()} torch threads; 4096-point clouds; medians in ms; "
          f"load average {os.getloadavg()[0]:.2f} at the start (other jobs inflate it all)")
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(4096, 3)) * [20.0, 20.0, 2.0]
    base = _common.median_ms(lambda: loop_features(pts), max(3, args.repeats // 5))
    rows = [("local features, per-point loop (baseline)", base, 1.0)]
    variants: list[tuple[str, dict[str, Any]]] = [
        ("local features k=20 (4)", {}),
        ("local features k=20 (all 10)", {"features": LPD_NET_FEATURES}),
        ("local features adaptive k 20..100 (4)", {"adaptive": True}),
        ("local features adaptive k (all 10)", {"adaptive": True, "features": LPD_NET_FEATURES}),
    ]
    for label, kw in variants:
        ms = _common.median_ms(partial(local_features, pts, **kw), args.repeats)
        rows.append((label, ms, base / ms))
    try:
        from seqlpd.plugins.registry import build

        m2dp = build("descriptor", "m2dp")
        ms = _common.median_ms(lambda: m2dp.describe([pts]), args.repeats)
        rows.append(("M2DP", ms, float("nan")))
    except Exception as exc:
        print(f"M2DP skipped: {exc}")
    port = 125.0   # PointNetVLAD PyTorch port, batch 1, per cloud (FINDINGS: 110-140 ms)
    for arch, ch in [("pointnetvlad", 3), ("lpd_light", 7)]:
        model = build_model(arch).eval()
        for b in (1, 8):
            x = torch.randn(b, 4096, ch)
            with torch.inference_mode():
                ms = _common.median_ms(partial(model, x), max(3, args.repeats // 3))
            rows.append((f"{arch} batch {b} (per cloud)", ms / b, port / (ms / b)))
    width = max(len(r[0]) for r in rows)
    print(f"{'what':<{width}}  {'ms':>9}  ratio")
    for label, ms, ratio in rows:
        print(f"{label:<{width}}  {ms:9.1f}  {ratio:5.2f}x")
    print("ratio: local features vs the per-point loop; networks vs the port's 125 ms/cloud")
    print(f"load average {os.getloadavg()[0]:.2f} at the end")


if __name__ == "__main__":
    main()
