# REDUCED CPU RECIPE, NOT THE PAPER'S. The full-size pointnetvlad network (256-d, 64 clusters),
# but 512-point submaps (paper: 4096); per step 1 query + 2 positives + 6 negatives (3 of
# them hard, mined from embeddings cached each epoch) + 1 other negative (paper: 2 + 18);
# lr 3e-5 (paper: 5e-5); BatchNorm layers kept on their running statistics (freeze_bn),
# because with 10-cloud tuples the first 100 steps of ordinary training always cost the
# network 20-25 validation points (docs/learned.md); every cloud turned to its canonical
# heading (PCA of x-y, signed by skewness) and jittered by up to 10 degrees; and a wall-time
# limit. Data: the simulator's demo route in 12 training worlds; worlds 202-203 pick the
# best epoch; worlds 300-302 stay unseen for benchmarks/table1.py.
architecture: pointnetvlad
model: {output_dim: 256}
data:
  source: sim
  route: demo
  frames: 0
  train_seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 101, 201]
  val_seeds: [202, 203]
  runs: 2
  num_points: 512
  stride: 5.0
  canonical_yaw: true
loss: {kind: quadruplet, margin1: 0.5, margin2: 0.2, positive: closest}
augment: {yaw: 10.0}
positives: 2
negatives: 6
hard_negatives: 3
freeze_bn: true
epochs: 100
steps_per_epoch: 100
validate_every: 1
time_limit_s: 1900
threads: 1
optim: {lr: 0.00003, decay: 0.9, decay_every: 5, min_lr: 0.00001}
seed: 0
device: auto
out: runs/pointnetvlad_cpu_frozen_bn
