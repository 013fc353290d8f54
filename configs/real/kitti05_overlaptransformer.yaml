# Real KITTI 05: OverlapTransformer descriptors of every scan (computed by the network's
# authors' pipeline), matched by SeqSLAM with the default pipeline's settings (5 steps 4 m
# apart along the poses) around each query's 50 nearest entries.
# Paths are relative to the folder seqlpd runs from (the repository root); the data is the
# shared real-data folder beside it (../shared/data/real_kitti/overlaptransformer/README).
name: kitti05_overlaptransformer_seqslam
dataset:
  type: descriptor_file
  params: {path: ../shared/data/real_kitti/overlaptransformer/05/descriptors.npy}
descriptor:
  type: precomputed
  params: {dim: 256}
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
