"""Writing closures and poses for pose-graph optimisers and trajectory tools (g2o, evo)."""

from seqlpd.export.closures import read_closures_csv, write_closures_csv
from seqlpd.export.g2o import read_g2o, write_g2o
from seqlpd.export.poses import write_kitti_poses, write_tum_poses

__all__ = ["read_closures_csv", "read_g2o", "write_closures_csv", "write_g2o",
           "write_kitti_poses", "write_tum_poses"]
