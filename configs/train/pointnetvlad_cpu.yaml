# REDUCED CPU RECIPE, NOT THE PAPER'S. The full-size pointnetvlad network (256-d, 64 clusters),
# but 512-point submaps (paper: 4096); per step 1 query + 2 positives + 6 negatives (3 of
# them hard, mined from embeddings cached each epoch) + 1 other negative (paper: 2 + 18);
# lr 1e-5 (paper: 5e-5; at 1e-4 the validation recall fell from the untrained network's 81.5 %
# to 54-61 % within 4 epochs); every cloud turned to its canonical heading (PCA of x-y,
# signed by skewness) before the network, because half the revisits of the demo route are
# driven the other way (the paper's Oxford runs are not): with random headings instead
# (augment.yaw 180) this network's validation recall stayed below the untrained one's for 7
# epochs; headings jittered by up to 10 degrees;
# and a wall-time limit, i.e. about a thousand steps instead of the paper's GPU epochs.
# Chosen from a measured step time (docs/learned.md, "CPU budget"). Data: the simulator's
# demo route (a block loop, driven again in another lane, then back the other way) in 12
# training worlds; worlds 202-203 pick the best epoch; worlds 300-302 stay unseen for
# benchmarks/table1.py.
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
epochs: 100
steps_per_epoch: 100
validate_every: 1
time_limit_s: 2100
threads: 1
optim: {lr: 0.00001, decay: 0.9, decay_every: 5, min_lr: 0.000005}
seed: 0
device: auto
out: runs/pointnetvlad_cpu
