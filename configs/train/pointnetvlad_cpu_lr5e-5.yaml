# The reduced CPU recipe of pointnetvlad_cpu.yaml at the paper's learning rate (5e-5) for 5
# epochs (500 steps), run after PointNetVLAD's main convs got the TensorFlow original's
# initialisation (Glorot weights, zero biases): it still loses to its untrained network
# (docs/learned.md), so nothing from it is shipped. Data as in pointnetvlad_cpu.yaml.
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
epochs: 5
steps_per_epoch: 100
validate_every: 1
time_limit_s: 2100
threads: 1
optim: {lr: 0.00005, decay: 0.9, decay_every: 5, min_lr: 0.000005}
seed: 0
device: auto
out: runs/pointnetvlad_cpu_lr5e-5
