"""The ``gicp`` verifier on real KITTI scans: a reverse revisit it must accept with the true
pose, and scans of another sequence it must reject, with each criterion's fitness.

KITTI 00 frame 9 is turned by 180 degrees about the sensor (a road driven the other way) and
registered against frame 0 (6.7 m away) as a map stores it (8192 points, 0.3 m voxels); then
KITTI 00 frame 0 against KITTI 05 frames 0, 3, 6 and 9. Needs ../shared/data/kitti_scans.
Each query is verified from the points a map would store of it, as the pipeline does
(``--query raw``: from its raw scan). ``--keep-voxel 0`` strides the raw scans instead, as
maps stored them before.

    python benchmarks/real_pair.py
    python benchmarks/real_pair.py --query raw
    python benchmarks/real_pair.py --keep-voxel 0
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import _common  # noqa: E402

SCANS = ROOT.parent / "shared" / "data" / "kitti_scans" / "sequences"


def main(argv: list[str] | None = None) -> None:
    """Print each criterion's decision, fitness and pose error."""
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--keep-voxel", type=float, default=0.3,
                    help="voxel (m) of the points a map keeps; 0 strides the raw scan")
    ap.add_argument("--query", choices=("stored", "raw"), default="stored",
                    help="verify from the query's stored points, as the pipeline does, or "
                    "from its raw scan (the rule before 2026-12-25)")
    _common.add_setup_only(ap)
    args = ap.parse_args(argv)
    if args.setup_only:
        return
    from seqlpd.data.kitti import KittiOdometry
    from seqlpd.eval.poses import pose_errors
    from seqlpd.verification.candidates import stride_points
    from seqlpd.verification.gicp import GICPVerifier, yaw_matrix

    logging.disable(logging.WARNING)
    a = KittiOdometry(path=str(SCANS / "00"), published_tr=True, partial=True)
    b = KittiOdometry(path=str(SCANS / "05"), published_tr=True, partial=True)
    turn = yaw_matrix(np.pi)
    query = a[9].points[:, :3] @ turn[:3, :3].T
    poses = a.poses.copy()
    poses[9] = poses[9] @ np.linalg.inv(turn)  # the turned scan's pose

    def stored(points: np.ndarray) -> np.ndarray:
        return stride_points(points, 8192, args.keep_voxel)

    def as_query(points: np.ndarray) -> np.ndarray:
        return stored(points) if args.query == "stored" else points

    for criterion in ("structure", "all"):
        v = GICPVerifier(criterion=criterion)
        res = v.verify(as_query(query), stored(a[0].points))
        assert res.relative_pose is not None
        t, r = pose_errors(res.relative_pose[None], np.array([9]), np.array([0]), poses)
        wrong = [v.verify(as_query(a[0].points), stored(b[j].points)).fitness
                 for j in (0, 3, 6, 9)]
        print(f"{criterion:9s} reverse revisit: accepted {res.accepted}, fitness "
              f"{res.fitness:.3f}, pose error {t[0]:.3f} m {r[0]:.3f} deg; other sequence: "
              f"fitness {', '.join(f'{w:.3f}' for w in wrong)}")


if __name__ == "__main__":
    main()
