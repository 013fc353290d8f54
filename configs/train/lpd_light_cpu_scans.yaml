# REDUCED CPU RECIPE, NOT THE PAPER'S: the shipped LPD-Light (lpd_light_cpu_canonical.yaml,
# trained on 512-point submaps) trained on, instead, single raw scans as the pipeline feeds
# them: each place is one VLP-16 scan every 2 m of a drive, ground removed by RANSAC and
# resampled to 512 points by seqlpd.data.submaps.scan_cloud, the function the descriptor
# itself calls at run time, then turned to its canonical heading. Drives: the demo route
# (both directions) in the 12 training worlds, plus a world along the real KITTI 05
# trajectory (seed 11). Worlds 202-203 pick the best epoch; demo worlds 300-302 and 701,
# and the drives along KITTI 00 and 08 (seeds 702, 704), stay unseen for the benchmarks.
# Tuple, loss and hard negatives as in lpd_light_cpu_canonical.yaml; lr 1e-4 (fine-tuning).
# Run configs/train/lpd_light_cpu_canonical.yaml first: its best checkpoint is the start here. (The
# shipped run started from that checkpoint as it shipped before, in fp16: sha256 c0fedf41...,
# `git show 8643957:seqlpd/assets/weights/lpd_light.pt`.)
architecture: lpd_light
model: {output_dim: 256}
init_weights: runs/lpd_light_cpu_canonical/best.pt
data:
  source: sim
  route: demo
  frames: 0
  unit: scan
  train_seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 101, 201]
  train_trajectories:
    - {seed: 11, trajectory: ../shared/data/kitti_poses/05.txt}
  val_seeds: [202, 203]
  runs: 2
  num_points: 512
  stride: 2.0
  canonical_yaw: true
loss: {kind: quadruplet, margin1: 0.5, margin2: 0.2, positive: closest}
augment: {yaw: 10.0}
positives: 2
negatives: 6
hard_negatives: 3
epochs: 100
steps_per_epoch: 100
validate_every: 1
time_limit_s: 2400
threads: 1
optim: {lr: 0.0001, decay: 0.9, decay_every: 5, min_lr: 0.00002}
seed: 0
device: auto
out: runs/lpd_light_cpu_scans
