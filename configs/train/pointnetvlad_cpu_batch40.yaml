# REDUCED CPU RECIPE, NOT THE PAPER'S. The full-size pointnetvlad network (256-d, 64 clusters),
# but 512-point submaps (paper: 4096); 4 tuples per step of 1 query + 2 positives + 6
# negatives (3 hard) + 1 other negative, i.e. 40 clouds per BatchNorm batch (paper: 2 tuples
# of 22), because with 10-cloud steps the BatchNorm statistics cost the network 20-25
# validation points in its first 100 steps (docs/learned.md); lr 5e-5 as the paper; every
# cloud turned to its canonical heading and jittered by up to 10 degrees; a wall-time limit.
# Data: the simulator's demo route in 12 training worlds; worlds 202-203 pick the best
# epoch; worlds 300-302 stay unseen for benchmarks/table1.py.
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
queries_per_step: 4
epochs: 100
steps_per_epoch: 25
validate_every: 1
time_limit_s: 1740
threads: 2
optim: {lr: 0.00005, decay: 0.9, decay_every: 5, min_lr: 0.00001}
seed: 0
device: auto
out: runs/pointnetvlad_cpu_batch40
