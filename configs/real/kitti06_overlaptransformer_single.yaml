# The single-frame baseline on the descriptors of kitti06_overlaptransformer.yaml.
extends: kitti06_overlaptransformer.yaml
name: kitti06_overlaptransformer_single
matcher:
  type: single_frame
  params: {exclude_recent: 50}
search:
  mode: exhaustive
