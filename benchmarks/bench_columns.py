"""Axis-0 reductions of an ``(N, 3)`` scan against the same reductions column by column.

Why ``seqlpd.core.columns`` exists: NumPy reduces a C-ordered ``(N, 3)`` array along axis 0
many times slower than it reduces its three strided columns one at a time. Prints the median
of ``--repeats`` timings of each form on one simulated VLP-16 and one HDL-64 scan (demo drive,
seed 300), and the ratio.

    python benchmarks/bench_columns.py [--repeats 200]
"""

from __future__ import annotations

import argparse
import sys
from functools import partial
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import _common


def main(argv: list[str] | None = None) -> int:
    """Print one row per sensor and reduction."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=200)
    _common.add_setup_only(ap)
    args = ap.parse_args(argv)
    if args.setup_only:
        return 0
    from seqlpd.core.columns import column_max, column_min
    from seqlpd.data.kitti import KittiOdometry
    from seqlpd.sim import cached_sequence

    print(_common.machine(f"numpy {np.__version__}"))
    print(f"{'scan':7s} {'points':>7s} {'reduction':10s} {'axis 0 ms':>10s} "
          f"{'columns ms':>11s} {'ratio':>6s}")
    for sensor in ("vlp16", "hdl64"):
        data = KittiOdometry(path=str(cached_sequence(seed=300, frames=0, route="demo",
                                                      sensor=sensor)))
        pts = np.ascontiguousarray(data[100].points[:, :3], dtype=np.float64)
        for name, slow, fast in (("min", np.min, column_min), ("max", np.max, column_max)):
            np.testing.assert_array_equal(slow(pts, axis=0), fast(pts))
            a = _common.median_ms(partial(slow, pts, axis=0), args.repeats)
            b = _common.median_ms(partial(fast, pts), args.repeats)
            print(f"{sensor:7s} {len(pts):7d} {name:10s} {a:10.3f} {b:11.3f} {a / b:6.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
