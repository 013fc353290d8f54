"""Reverse-revisit retrieval with M2DP: does the descriptor survive a 180-degree yaw?

    python benchmarks/m2dp_yaw.py

The 20 real KITTI scans in ../shared/data/kitti_scans (frames 0-9 of sequences 00 and 05) are
cut to 4096 random points each. Each one, rotated 180 degrees about z (a road driven the
other way), queries a database of the unrotated cuts. A query succeeds if its nearest
descriptor is the same scan or a neighbouring frame (|i - j| <= 1) of the same sequence. The
script reports this for both PCA sign rules, once as stated and once with the query's own
scan left out of the database (so only a neighbouring frame counts), with unrotated queries for
comparison.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from seqlpd.descriptors.m2dp import M2DP

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _common

SCANS = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "kitti_scans" / "sequences"
N_POINTS = 4096


def load_cuts() -> tuple[list[np.ndarray], list[tuple[str, int]]]:
    """The 4096-point cuts of every scan found, with (sequence, frame) labels."""
    clouds, labels = [], []
    for seq_dir in sorted(SCANS.iterdir()):
        for path in sorted((seq_dir / "velodyne").glob("*.bin")):
            xyz = np.fromfile(path, dtype=np.float32).reshape(-1, 4)[:, :3].astype(np.float64)
            frame = int(path.stem)
            rng = np.random.default_rng(1000 * int(seq_dir.name) + frame)
            clouds.append(xyz[rng.choice(len(xyz), N_POINTS, replace=False)])
            labels.append((seq_dir.name, frame))
    return clouds, labels


def success_rate(queries: np.ndarray, database: np.ndarray, labels: list[tuple[str, int]],
                 *, exclude_self: bool) -> float:
    """Fraction of queries whose nearest database entry is the same scan or a neighbour."""
    dist = np.linalg.norm(queries[:, None, :] - database[None, :, :], axis=2)
    if exclude_self:
        np.fill_diagonal(dist, np.inf)
    hits = 0
    for i, j in enumerate(np.argmin(dist, axis=1)):
        (seq_q, f_q), (seq_d, f_d) = labels[i], labels[j]
        hits += seq_q == seq_d and abs(f_q - f_d) <= 1
    return hits / len(labels)


def main(argv: list[str] | None = None) -> int:
    """Print the success rates per sign rule (writes no files); 2 if the scans are missing."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    _common.add_setup_only(ap)
    args = ap.parse_args(argv)
    if args.setup_only:
        return 0
    if not SCANS.exists():
        print(f"real KITTI scans not found at {SCANS}", file=sys.stderr)
        return 2
    clouds, labels = load_cuts()
    flip = np.diag([-1.0, -1.0, 1.0])  # 180 degrees about z
    print(f"{len(clouds)} real KITTI scans, cut to {N_POINTS} points; "
          f"success = nearest is the same scan or a neighbouring frame (|i-j| <= 1)")
    print(f"{'sign_rule':<10} {'yaw 180, self in db':>20} {'yaw 180, self out':>18} "
          f"{'no yaw, self out':>17}")
    for rule in ("matlab", "skew"):
        m2dp = M2DP(sign_rule=rule)
        database = m2dp.describe(clouds)
        turned = m2dp.describe([c @ flip.T for c in clouds])
        row = [success_rate(turned, database, labels, exclude_self=False),
               success_rate(turned, database, labels, exclude_self=True),
               success_rate(database, database, labels, exclude_self=True)]
        print(f"{rule:<10} {row[0]:>20.0%} {row[1]:>18.0%} {row[2]:>17.0%}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
