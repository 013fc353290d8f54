# The paper's Table 1 as an ablation: three descriptors, each with the single-frame and the
# sequence (SeqSLAM) matcher, on simulated worlds not used for training (seeds 101 and 108).
# One world is built around the real KITTI 08 trajectory, whose revisits are all driven in
# the opposite direction; its first revisit is at frame 1411, so 1600 frames are simulated.
# PointNetVLAD and LPD-Light use shipped weights when seqlpd ships them (weights: auto);
# otherwise they run untrained, and the report says so. Matcher settings are the demo's
# (docs/matching.md explains why contrast enhancement is off and partial sequences are on).
name: paper_table1
description: >-
  M2DP, PointNetVLAD and LPD-Light, single-frame vs sequence matching, on held-out
  simulated worlds (a demo-route world and the real KITTI 08 trajectory).
base:
  extends: ../m2dp.yaml
  runtime: {plots: false, progress: false, batch_size: 16}
datasets:
  - label: sim_demo_s101
    type: sim
    params: {route: demo, seed: 101, sensor: vlp16}
  - label: sim_kitti08
    type: sim
    params: {trajectory: ../shared/data/kitti_poses/08.txt, frames: 1600, seed: 108,
             sensor: vlp16}
axes:
  descriptor:
    - {label: m2dp, type: m2dp, params: {sign_rule: skew}}
    - {label: pointnetvlad, type: pointnetvlad, params: {weights: auto, num_points: 4096}}
    - {label: lpd_light, type: lpd_light, params: {weights: auto, num_points: 4096}}
  matcher:
    - {label: single_frame, type: single_frame, params: {exclude_recent: 50}}
    - {label: seqslam, type: seqslam,
       params: {ds: 10, vmin: 0.8, vmax: 1.2, vstep: 0.1, contrast_window: 0, min_length: 3,
                exclude_recent: 50}}
