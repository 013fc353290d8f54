# The single-frame baseline on the same drive and descriptors as m2dp.yaml.
extends: m2dp.yaml
name: m2dp_single_frame
matcher:
  type: single_frame
  params: {exclude_recent: 50}
search:
  mode: exhaustive
