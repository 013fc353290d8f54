# The default pipeline of `seqlpd demo`: M2DP descriptors, K-means++ with the elbow method,
# coarse-to-fine search and SeqSLAM sequence matching, on the built-in simulated drive.
#
# Two choices differ from the published defaults, both measured on this drive (docs/matching.md):
# - M2DP signs its PCA axes by skewness (sign_rule: skew): with MATLAB's sign rule the
#   reverse revisits, two thirds of this drive's loop frames, are almost never recognised;
# - SeqSLAM runs without local contrast enhancement and scores partial sequences down to 3
#   frames: over a 10-frame window of a 1 m/frame drive, contrast enhancement flattens the
#   few metres where a true match lies, and the first frames of a revisit need short windows.
name: m2dp_seqslam
dataset:
  type: sim
  params: {route: demo, seed: 7}
descriptor:
  type: m2dp
  params: {sign_rule: skew}
clusterer:
  type: kmeans_elbow
  params: {k_min: 2, k_max: 40}
matcher:
  type: seqslam
  params: {ds: 10, vmin: 0.8, vmax: 1.2, vstep: 0.1, contrast_window: 0, min_length: 3,
           exclude_recent: 50}
search:
  mode: coarse_to_fine
  top_clusters: 2
evaluation:
  radius: 4.0
  min_gap_frames: 50
