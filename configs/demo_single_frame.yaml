# The single-frame baseline on the same drive, descriptors and candidates as demo.yaml: the
# nearest entry by Scan Context's column-shift distance among each query's 50 nearest by
# ring key.
extends: demo.yaml
name: demo_single_frame_scancontext
matcher:
  type: single_frame
  params: {exclude_recent: 50}
search:
  mode: nearest
  top_k: 50
  spread: 0
