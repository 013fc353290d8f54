# The single-frame baseline on the descriptors of kitti05_overlaptransformer.yaml.
extends: kitti05_overlaptransformer.yaml
name: kitti05_overlaptransformer_single
matcher:
  type: single_frame
  params: {exclude_recent: 50}
search:
  mode: exhaustive
