# The paper's pipeline (SeqLPD): LPD-Light descriptors, K-means++ with the elbow method,
# coarse-to-fine search and SeqSLAM sequence matching, on the built-in simulated drive.
#
# weights: auto takes the shipped LPD-Light (seqlpd/assets/weights/manifest.json): a REDUCED
# CPU RECIPE, not the paper's (docs/learned.md), trained on single raw scans prepared as this
# descriptor prepares them (ground removed, 512 points, canonical heading); the descriptor
# reads the point count and the heading rule from the checkpoint. On this drive (seed 7, one
# of its training worlds) it gives max F1 0.661, on the held-out world 300 0.612, below
# M2DP's 0.848 there (configs/m2dp.yaml), so m2dp.yaml and demo.yaml stay ahead of it.
# Matcher and search settings are those of configs/m2dp.yaml.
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
