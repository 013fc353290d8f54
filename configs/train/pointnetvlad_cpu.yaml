# REDUCED CPU RECIPE, NOT THE PAPER'S. The full-size pointnetvlad network (256-d, 64 clusters),
# but 512-point submaps (paper: 4096); per step 1 query + 2 positives + 6 negatives (3 of
# them hard, mined from embeddings cached each epoch) + 1 other negative (paper: 2 + 18);
# lr 1e-4 (paper: 5e-5; 3e-4 diverged within 4 epochs here); and a wall-time limit of
# 19 minutes on one niced, shared CPU core, i.e. a few hundred steps instead of the
# paper's GPU epochs. Chosen from a measured step
# time (docs/learned.md, "CPU budget"). Data: the simulator's demo route (a block loop,
# driven again, then back the other way) in 4 training worlds; world 202 picks the best
# epoch; worlds 300-302 stay unseen for benchmarks/table1.py.
architecture: pointnetvlad
model: {output_dim: 256}
data:
  source: sim
  route: demo
  frames: 0
  train_seeds: [0, 7, 101, 201]
  val_seeds: [202]
  runs: 2
  num_points: 512
  stride: 5.0
loss: {kind: quadruplet, margin1: 0.5, margin2: 0.2, positive: closest}
positives: 2
negatives: 6
hard_negatives: 3
epochs: 60
steps_per_epoch: 40
validate_every: 1
time_limit_s: 1140
optim: {lr: 0.0001, decay: 0.9, decay_every: 5, min_lr: 0.00005}
threads: 1
seed: 0
device: auto
out: runs/pointnetvlad_cpu
