# The default pipeline of `seqlpd demo`: M2DP descriptors, K-means++ with the elbow method,
# coarse-to-fine search and SeqSLAM sequence matching, on the built-in simulated drive.
name: demo_seqlpd_m2dp
dataset:
  type: sim
  params: {route: demo, seed: 7}
descriptor:
  type: m2dp
clusterer:
  type: kmeans_elbow
  params: {k_min: 2, k_max: 40}
matcher:
  type: seqslam
  params: {ds: 10, vmin: 0.8, vmax: 1.2, vstep: 0.1, contrast_window: 10, exclude_recent: 50}
search:
  mode: coarse_to_fine
  top_clusters: 3
evaluation:
  radius: 4.0
  min_gap_frames: 50
