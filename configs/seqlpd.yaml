# The paper's pipeline (SeqLPD): LPD-Light descriptors, K-means++ with the elbow method,
# coarse-to-fine search and SeqSLAM sequence matching, on the built-in simulated drive.
#
# weights: auto takes the shipped LPD-Light weights (seqlpd/assets/weights/manifest.json)
# when there are any. At present none are shipped: the CPU training runs were not better than
# an untrained network on held-out worlds (docs/learned.md), so this config runs, with a
# warning, an UNTRAINED LPD-Light (max F1 0.097 on this drive; use configs/demo.yaml for a
# working pipeline). Training submaps are ground-free, so raw scans have their ground plane
# removed first (remove_ground); num_points defaults to the checkpoint's training size.
# Matcher and search settings are those of configs/demo.yaml.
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
