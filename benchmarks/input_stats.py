"""Real scans against simulated ones, as a learned descriptor sees them.

Each scan goes through :func:`seqlpd.data.submaps.scan_cloud` (RANSAC ground removal, no
resampling), the first step of ``LearnedDescriptor.prepare`` and of the scan training sets,
and the table gives per sensor the medians over scans of: raw points, the fraction the ground
removal keeps, percentiles of the kept points' horizontal range and of their height. A
network trained on one row's clouds meets another row's at run time; rows of one sensor
should agree before a simulated training set stands in for real scans.

Real: the 20 KITTI HDL-64 scans of ../shared/data/kitti_scans and the VLP-16 scan of
../shared/data/lidar_iris. Simulated: every ``--every``-th scan of the demo drives of
``--seeds`` with each sensor (simulated on first use, cached).

    python benchmarks/input_stats.py [--seeds 300] [--every 30]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import _common
from real_retrieval import SCANS as KITTI_SCANS
from real_retrieval import load_scans

SHARED = KITTI_SCANS.parents[1]
VLP16_SCAN = SHARED / "lidar_iris" / "16line.pcd"
PERCENTILES = (25, 50, 75, 95)
HEIGHTS = (5, 50, 95)


def cloud_stats(clouds: list[np.ndarray]) -> dict[str, Any]:
    """Medians over ``clouds`` of the prepared-input statistics."""
    from seqlpd.data.submaps import scan_cloud

    rows = []
    for c in clouds:
        kept = scan_cloud(c, None, ground=True, seed=0)
        rng = np.hypot(kept[:, 0], kept[:, 1])
        rows.append([len(c), len(kept) / len(c), *np.percentile(rng, PERCENTILES),
                     *np.percentile(kept[:, 2], HEIGHTS)])
    med = np.median(np.asarray(rows), axis=0)
    k = len(PERCENTILES)
    return {"scans": len(clouds), "raw_points": int(med[0]), "kept": float(med[1]),
            "range_m": {f"p{p}": float(v) for p, v in zip(PERCENTILES, med[2:2 + k], strict=True)},
            "height_m": {f"p{p}": float(v) for p, v in zip(HEIGHTS, med[2 + k:], strict=True)}}


def simulated(seed: int, sensor: str, every: int) -> list[np.ndarray]:
    """Every ``every``-th scan of the demo drive of ``seed`` with ``sensor``."""
    from seqlpd.data.kitti import KittiOdometry
    from seqlpd.sim import cached_sequence

    data = KittiOdometry(path=str(cached_sequence(seed=seed, frames=0, route="demo",
                                                  sensor=sensor)))
    return [data[i].points for i in range(0, len(data), every)]


def main(argv: list[str] | None = None) -> int:
    """Print the table (and write ``--json``); 1 if a real scan is missing."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[300])
    ap.add_argument("--every", type=int, default=30, help="take every N-th simulated scan")
    ap.add_argument("--json", type=Path, default=None)
    _common.add_setup_only(ap)
    args = ap.parse_args(argv)
    _common.prepare_output(args.json)
    if args.setup_only:
        return 0
    if not KITTI_SCANS.is_dir() or not VLP16_SCAN.is_file():
        print(f"real scans not found under {SHARED}", file=sys.stderr)
        return 1
    from seqlpd.data.formats import read_pcd

    rows = {"real HDL-64 (KITTI 00, 05)": cloud_stats(load_scans()[0]),
            "real VLP-16 (lidar_iris)": cloud_stats([read_pcd(VLP16_SCAN)[:, :3]])}
    for sensor in ("hdl64", "vlp16"):
        clouds = [c for s in args.seeds for c in simulated(s, sensor, args.every)]
        rows[f"simulated {sensor} (demo {args.seeds})"] = cloud_stats(clouds)
    print(f"{'source':34s} {'scans':>5s} {'points':>7s} {'kept':>5s}  "
          f"range p25/p50/p75/p95 (m)   height p5/p50/p95 (m)")
    for name, r in rows.items():
        rng = "/".join(f"{v:.1f}" for v in r["range_m"].values())
        hgt = "/".join(f"{v:.2f}" for v in r["height_m"].values())
        print(f"{name:34s} {r['scans']:5d} {r['raw_points']:7d} {r['kept']:5.2f}  "
              f"{rng:26s}  {hgt}")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
