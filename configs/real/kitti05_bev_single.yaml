# The single-frame baseline on the descriptors of kitti05_bev.yaml.
extends: kitti05_bev.yaml
name: kitti05_bev_single
matcher:
  type: single_frame
  params: {exclude_recent: 50}
search:
  mode: exhaustive
