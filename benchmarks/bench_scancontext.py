"""Scan Context speed: the vectorised plugin against a pure-Python loop, in the same run.

The baseline is written the way the popular pure-Python Scan Context is (one Python step per
point to build the descriptor; one per shift and per column for the distance), so the ratio
shows what vectorising buys. Run: ``python benchmarks/bench_scancontext.py [--scan FILE.bin]``.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import _common  # noqa: E402

from tests.test_scancontext import slow_distance, slow_scan_context  # noqa: E402  reference loops

DEFAULT_SCANS = REPO.parent / "shared" / "data" / "kitti_scans" / "sequences" / "00" / "velodyne"


def main(argv: list[str] | None = None) -> None:
    """Time describe, one distance, a 10-candidate distance and a whole match query."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--scan", type=Path, default=DEFAULT_SCANS / "000000.bin")
    ap.add_argument("--other", type=Path, default=DEFAULT_SCANS / "000005.bin")
    _common.add_setup_only(ap)
    args = ap.parse_args(argv)
    if args.setup_only:
        return
    from seqlpd.descriptors.scancontext import ScanContext
    from seqlpd.matching.scancontext import ScanContextMatcher, scan_context_distance

    for path in (args.scan, args.other):
        if not path.exists():
            raise SystemExit(f"scan not found: {path} (real KITTI scans live in "
                             f"../shared/data/kitti_scans)")
    a = np.fromfile(args.scan, dtype=np.float32).reshape(-1, 4)
    b = np.fromfile(args.other, dtype=np.float32).reshape(-1, 4)
    try:
        import torch
        threads = str(torch.get_num_threads())
    except ImportError:
        threads = "n/a (torch not installed)"
    print(f"machine: {os.cpu_count()} CPUs, torch threads {threads}, numpy {np.__version__}, "
          f"load average {os.getloadavg()[0]:.1f} (timings scale with it)")
    print(f"scan: {args.scan} ({len(a)} points)")

    sc = ScanContext()
    da, db = sc.describe([a, b])
    ref = slow_scan_context(a)
    assert np.allclose(ref, da.reshape(20, 60), atol=1e-4), "vectorised != loop descriptor"
    ra, rb = da.reshape(20, 60).astype(np.float64), db.reshape(20, 60).astype(np.float64)
    want, _ = slow_distance(ra, rb)
    got, _ = scan_context_distance(da, db)
    assert abs(want - got) < 1e-4, f"distance mismatch {want} vs {got}"

    rows = []
    base = _common.median_ms(lambda: slow_scan_context(a), 3)
    fast = _common.median_ms(lambda: sc.describe([a]), 30)
    rows.append(("describe one full scan", base, fast))
    base_d = _common.median_ms(lambda: slow_distance(ra, rb), 5)
    fast_d = _common.median_ms(lambda: scan_context_distance(da, db), 300)
    rows.append(("distance, one pair (60 shifts)", base_d, fast_d))
    m = ScanContextMatcher()
    rng = np.random.default_rng(0)
    database = np.abs(da + rng.normal(0, 0.3, (1000, 1200))).astype(np.float32)
    m.fit(database)
    cands = np.arange(10)
    fast_10 = _common.median_ms(lambda: m.compare(da, cands), 300)
    rows.append(("distance, 10 candidates at once", 10 * base_d, fast_10))
    fast_q = _common.median_ms(lambda: m.match(da[None], query_index=999, k=1), 300)
    rows.append(("match: tree + 10 distances (N=1000)", 10 * base_d, fast_q))

    print(f"{'what':40s} {'loop ms':>10s} {'vectorised ms':>14s} {'speed-up':>9s}")
    for what, slow, quick in rows:
        print(f"{what:40s} {slow:10.2f} {quick:14.3f} {slow / quick:8.0f}x")
    print("(loop figures for 10 candidates are 10 x the single-pair loop median)")


if __name__ == "__main__":
    main()
