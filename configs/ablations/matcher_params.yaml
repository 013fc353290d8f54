# SeqLPD's matcher parameters: the sequence length ds, the velocity range (vmin, vmax zipped,
# so each pair is one band around 1) and the cluster count of the coarse search (the K-means
# elbow search bounded to a fixed K). M2DP descriptors on one simulated drive: they are
# extracted once and every run reuses them; each K is clustered once.
name: matcher_params
description: SeqSLAM ds, velocity band and cluster count on M2DP descriptors of a simulated drive.
base:
  extends: ../m2dp.yaml
  runtime: {plots: false, progress: false}
datasets:
  - label: sim_demo_s7
    type: sim
    params: {route: demo, seed: 7}
axes:
  matcher.params.ds: [5, 10, 20]
  matcher.params.vmin: [0.9, 0.8, 0.6]
  matcher.params.vmax: [1.1, 1.2, 1.5]
  clusterer.params.k_min: [8, 16, 32]
  clusterer.params.k_max: [8, 16, 32]
zip:
  - [matcher.params.vmin, matcher.params.vmax]
  - [clusterer.params.k_min, clusterer.params.k_max]
