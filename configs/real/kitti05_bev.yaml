# Real KITTI 05: BEV density images of every scan (BEVPlace's data), described by bev_polar
# (ring-wise Fourier magnitudes of the polar density: yaw invariant) and matched by SeqSLAM
# around each query's 50 nearest entries. Paths are relative to the repository root.
name: kitti05_bev_seqslam
dataset:
  type: bev_images
  params: {path: ../shared/data/real_kitti/bev/05}
descriptor:
  type: bev_polar
  params: {weight: intensity}
matcher:
  type: seqslam
  params: {ds: 5, vmin: 0.8, vmax: 1.2, vstep: 0.1, contrast_window: 0, min_length: 2,
           exclude_recent: 50, spacing: 4.0, max_frames: 60, end_weight: 1.0}  # demo.yaml's
search:
  mode: nearest
  top_k: 50
  spread: 2
evaluation:
  radius: 4.0
  min_gap_frames: 50
runtime:
  plots: false
