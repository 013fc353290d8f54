"""Dataset readers (KITTI, PointNetVLAD, scan folders, kiss-icp), submaps and ground truth."""
