# Candidate LPD-Light checkpoints on the drives of configs/ablations/table1_raw_scans.yaml
# (raw VLP-16 scans of the unseen worlds 701, 702 and 704), before one is shipped: M2DP
# with the skew rule, the shipped LPD-Light, and the best epochs of
# configs/train/lpd_light_cpu_scans_fine.yaml (4 m / 10 m tuples) and
# configs/train/lpd_light_cpu_scans_long.yaml (the control with the shipped 10 m / 50 m
# tuples), single frame and SeqSLAM. Run from the repository root after both trainings:
#   seqlpd ablate benchmarks/configs/ablations/table1_raw_scans_candidates.yaml
name: table1_raw_scans_candidates
description: >-
  Candidate LPD-Light checkpoints against M2DP and the shipped LPD-Light on raw VLP-16
  scans of three unseen simulated drives.
base:
  extends: ../../../configs/m2dp.yaml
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
    - {label: lpd_light, type: lpd_light, params: {weights: auto, remove_ground: true}}
    - {label: lpd_light_fine, type: lpd_light,
       params: {weights: runs/lpd_light_cpu_scans_fine/best.pt, remove_ground: true}}
    - {label: lpd_light_long, type: lpd_light,
       params: {weights: runs/lpd_light_cpu_scans_long/best.pt, remove_ground: true}}
  matcher:
    - {label: single_frame, type: single_frame, params: {exclude_recent: 50}}
    - {label: seqslam, type: seqslam,
       params: {ds: 10, vmin: 0.8, vmax: 1.2, vstep: 0.1, contrast_window: 0, min_length: 3,
                exclude_recent: 50}}
