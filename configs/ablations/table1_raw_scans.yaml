# SeqLPD's Table I on raw single scans, as the pipeline feeds them (issue 16): M2DP and the
# shipped and untrained PointNetVLAD and LPD-Light, each with the single-frame and the
# SeqSLAM matcher, on simulated drives that no training run and no tuning used: the demo
# route in world 701, and the full real KITTI 00 and 08 trajectories in worlds 702 and 704
# (every third scan, about 3 m apart; 08's revisits are all driven the other way). The
# learned descriptors remove each scan's ground first and resample it to 512 points turned
# to its canonical heading, as both checkpoints were trained; the untrained rows take the
# same input. Matcher settings are the demo's.
name: table1_raw_scans
description: >-
  M2DP, PointNetVLAD and LPD-Light (shipped and untrained), single-frame vs SeqSLAM, on raw
  VLP-16 scans of three unseen simulated drives.
base:
  extends: ../m2dp.yaml
  runtime: {plots: false, progress: false, batch_size: 16}
datasets:
  - label: demo_s701
    type: sim
    params: {route: demo, seed: 701}
  - label: kitti00_s702_every3
    type: sim
    params: {trajectory: ../shared/data/kitti_poses/00.txt, seed: 702, stride: 3}
  - label: kitti08_s704_every3
    type: sim
    params: {trajectory: ../shared/data/kitti_poses/08.txt, seed: 704, stride: 3}
axes:
  descriptor:
    - {label: m2dp, type: m2dp, params: {sign_rule: skew}}
    - {label: pointnetvlad_untrained, type: pointnetvlad,
       params: {weights: null, num_points: 512, canonical_yaw: true, remove_ground: true}}
    - {label: pointnetvlad, type: pointnetvlad, params: {weights: auto, remove_ground: true}}
    - {label: lpd_light_untrained, type: lpd_light,
       params: {weights: null, num_points: 512, canonical_yaw: true, remove_ground: true}}
    - {label: lpd_light, type: lpd_light, params: {weights: auto, remove_ground: true}}
  matcher:
    - {label: single_frame, type: single_frame, params: {exclude_recent: 50}}
    - {label: seqslam, type: seqslam,
       params: {ds: 10, vmin: 0.8, vmax: 1.2, vstep: 0.1, contrast_window: 0, min_length: 3,
                exclude_recent: 50}}
