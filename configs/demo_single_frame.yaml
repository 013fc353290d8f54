# The single-frame baseline on the same drive and descriptors as demo.yaml.
extends: demo.yaml
name: demo_single_frame_m2dp
matcher:
  type: single_frame
  params: {exclude_recent: 50}
search:
  mode: exhaustive
