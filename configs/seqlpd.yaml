# The paper's pipeline (SeqLPD): LPD-Light descriptors, K-means++ with the elbow method,
# coarse-to-fine search and SeqSLAM sequence matching, on the built-in simulated drive.
#
# LPD-Light uses the shipped weights (weights: auto; see seqlpd/assets/weights/manifest.json
# and docs/learned.md: a reduced CPU training recipe on simulated worlds, not the paper's).
# They were trained on ground-free submaps, so raw scans have their ground plane removed
# first (remove_ground), and each scan is resampled to the training size (num_points
# defaults to the checkpoint's). Matcher and search settings are those of configs/demo.yaml.
name: seqlpd_lpd_light
dataset:
  type: sim
  params: {route: demo, seed: 7}
descriptor:
  type: lpd_light
  params: {weights: auto, remove_ground: true}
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
