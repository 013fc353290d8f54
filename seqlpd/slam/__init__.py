"""The SLAM back end: a pose graph over keyframes whose loop edges are seqlpd's verified
closures, optimised by GTSAM with a robust kernel (``pip install seqlpd[slam]``)."""

from seqlpd.slam.pose_graph import PoseGraph, PoseGraphParams

__all__ = ["PoseGraph", "PoseGraphParams"]
