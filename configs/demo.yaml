# The default pipeline of `seqlpd demo`, on the built-in simulated drive: Scan Context
# descriptors (Kim and Kim, IROS 2018) and SeqSLAM sequence matching on Scan Context's own
# column-shift distance. The sequence is measured in metres along the poses (5 steps 4 m
# apart, partial sequences down to 2 steps, the candidate's own step weighted twice) and runs
# around each query's 50 nearest entries by ring key (yaw-invariant, so reverse revisits are
# candidates too). Recent frames are excluded by 50 frames, the evaluation's gap. Settings
# chosen on drives along KITTI 05 (seed 11) and 08 (seed 21); figures on other seeds:
# docs/matching.md. Each query's Scan Context is also compared from 2 m to either side
# (lateral_offsets), for a road driven back in the other lane. A best match scoring below
# -0.44 (a mean distance above 0.44) never reaches a verifier: on those tuning drives, at 1 m
# and 3 m per frame, that skips 63-85% of the queries and keeps at least 98% of the right
# best matches (benchmarks/verification_gate.py, docs/slam.md).
name: demo_seqlpd_scancontext
dataset:
  type: sim
  params: {route: demo, seed: 7}
descriptor:
  type: scancontext
  params: {num_rings: 20, num_sectors: 60, max_range: 80.0, sensor_height: 2.0,
           lateral_offsets: [-2.0, 2.0]}
clusterer: null
matcher:
  type: seqslam
  params: {ds: 5, vmin: 0.8, vmax: 1.2, vstep: 0.1, contrast_window: 0, min_length: 2,
           exclude_recent: 50, spacing: 4.0, max_frames: 60, end_weight: 1.0}
search:
  mode: nearest
  top_k: 50
  spread: 2
online:
  threshold: -0.44
evaluation:
  radius: 4.0
  min_gap_frames: 50
