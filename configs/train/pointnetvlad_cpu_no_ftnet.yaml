# pointnetvlad_cpu_lr5e-5.yaml (the reduced CPU recipe at the paper's lr 5e-5) with the 64x64
# feature transform kept at its identity (model.feature_transform: false), because its T-Net
# is what the first training steps wreck (docs/learned.md); 3 epochs. Data as there.
architecture: pointnetvlad
model: {output_dim: 256, feature_transform: false}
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
epochs: 3
steps_per_epoch: 100
validate_every: 1
time_limit_s: 2100
threads: 1
optim: {lr: 0.00005, decay: 0.9, decay_every: 5, min_lr: 0.000005}
seed: 0
device: auto
out: runs/pointnetvlad_cpu_no_ftnet
