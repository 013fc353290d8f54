# REDUCED CPU RECIPE, NOT THE PAPER'S: the shipped PointNetVLAD (pointnetvlad_cpu_no_ftnet.yaml,
# feature transform at identity, trained on 512-point submaps) trained on single raw scans
# as the pipeline feeds them, with the data of lpd_light_cpu_scans.yaml (one scan every 2 m,
# ground removed and resampled by seqlpd.data.submaps.scan_cloud, canonical heading; the
# demo route in 12 worlds plus a world along KITTI 05). lr 5e-5 as its submap recipe.
# Run configs/train/pointnetvlad_cpu_no_ftnet.yaml first: its best checkpoint is the start here.
# (The shipped run started from that checkpoint as it shipped before, in fp16: sha256
# bc526faa..., `git show 8643957:seqlpd/assets/weights/pointnetvlad.pt`.)
architecture: pointnetvlad
model: {output_dim: 256, feature_transform: false}
init_weights: runs/pointnetvlad_cpu_no_ftnet/best.pt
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
optim: {lr: 0.00005, decay: 0.9, decay_every: 5, min_lr: 0.000005}
seed: 0
device: auto
out: runs/pointnetvlad_cpu_scans
