# The single-frame baseline on the descriptors of kitti00_bev.yaml.
extends: kitti00_bev.yaml
name: kitti00_bev_single
matcher:
  type: single_frame
  params: {exclude_recent: 50}
search:
  mode: exhaustive
