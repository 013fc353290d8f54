# The candidates of table1_raw_scans_candidates.yaml again, on two drives that nothing had
# looked at when it ran: worlds 706 and 709 along the real KITTI 06 and 09 trajectories
# (every third scan, raw VLP-16). A candidate that looked better on the first drives is
# shipped only if it is better here too. Run from the repository root:
#   seqlpd ablate benchmarks/configs/ablations/table1_raw_scans_confirm.yaml
name: table1_raw_scans_confirm
description: >-
  Candidate LPD-Light checkpoints against M2DP and the shipped LPD-Light on raw VLP-16
  scans of two fresh simulated drives along KITTI 06 and 09.
base:
  extends: ../../../configs/m2dp.yaml
  runtime: {plots: false, progress: false, batch_size: 16}
datasets:
  - label: kitti06_s706_every3
    type: sim
    params: {trajectory: ../shared/data/kitti_poses/06.txt, seed: 706, stride: 3}
  - label: kitti09_s709_every3
    type: sim
    params: {trajectory: ../shared/data/kitti_poses/09.txt, seed: 709, stride: 3}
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
