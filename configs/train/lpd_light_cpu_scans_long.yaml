# REDUCED CPU RECIPE, NOT THE PAPER'S: the shipped LPD-Light (lpd_light_cpu_scans.yaml)
# trained further on the same scans with the same 10 m / 50 m tuples: the control of
# lpd_light_cpu_scans_fine.yaml (which changes only the radii), run side by side with it,
# one torch thread each. Its epoch is picked by the same validation Recall@1 within 4 m.
# 300 steps per epoch (lpd_light_cpu_scans.yaml: 100): each epoch's hard-negative refresh
# and validation embed about 5,300 scans: about 260 s on one thread, nearly 3 times the
# time of 100 steps (the first start at 100 steps, CHANGELOG 2026-12-22).
# init_weights names the shipped LPD-Light: the run of 2026-12-22 started from the file of
# sha256 57067483... (seqlpd/assets/weights/manifest.json). Result: not shipped
# (docs/learned.md, "Longer training on scans").
architecture: lpd_light
model: {output_dim: 256}
init_weights: lpd_light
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
  positive_radius: 10.0
  negative_radius: 50.0
  val_radius: 4.0
loss: {kind: quadruplet, margin1: 0.5, margin2: 0.2, positive: closest}
augment: {yaw: 10.0}
positives: 2
negatives: 6
hard_negatives: 3
epochs: 100
steps_per_epoch: 300
validate_every: 1
time_limit_s: 3000
threads: 1
optim: {lr: 0.0001, decay: 0.9, decay_every: 5, min_lr: 0.00002}
seed: 0
device: auto
out: runs/lpd_light_cpu_scans_long
