# A CPU smoke run (a few minutes on 2 cores), NOT the paper's recipe: procedural toy worlds,
# 256-point clouds, a reduced NetVLAD (8 clusters, 32-d), 6 negatives, lr 1e-3.
# It shows that the loss falls and held-out Recall@1 rises above the untrained model's.
architecture: lpd_light
model: {output_dim: 32, clusters: 8}
data:
  source: toy
  train_seeds: [0, 1, 2]
  val_seeds: [100, 101]
  places: 20
  num_points: 256
negatives: 6
epochs: 3
steps_per_epoch: 10
optim: {lr: 0.001, min_lr: 0.0001}
device: cpu
out: runs/smoke_cpu
