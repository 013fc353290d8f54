# REDUCED CPU RECIPE, NOT THE PAPER'S: lpd_light_cpu_scans.yaml continued on scans of both
# simulated LiDARs. Each demo-route training and validation world is driven twice, once with
# the VLP-16 and once with the HDL-64 (data.sensors; the world along KITTI 05 keeps its VLP-16
# drive only); the two drives share the world's places, so an
# HDL-64 scan of a place is a positive of the VLP-16 scans of that place. Why: the real KITTI
# scans are HDL-64 and, after ground removal, lie far lower and nearer than simulated VLP-16
# scans (python benchmarks/input_stats.py), so a network trained on VLP-16 alone meets a
# cloud it never saw. Places, tuple, loss, hard negatives and augmentation as in
# lpd_light_cpu_scans.yaml, but 250 steps per epoch (the hard-negative refresh embeds all
# 6,847 training scans, twice as many, once per epoch) and a 30-minute wall limit; worlds
# 202-203 pick the best epoch; demo worlds 300-302 and 701 and the drives along KITTI 00 and
# 08 (seeds 702, 704) stay unseen for the benchmarks.
# Run configs/train/lpd_light_cpu_scans.yaml first: its best checkpoint is the start here.
architecture: lpd_light
model: {output_dim: 256}
init_weights: runs/lpd_light_cpu_scans/best.pt
data:
  source: sim
  route: demo
  frames: 0
  unit: scan
  sensors: [vlp16, hdl64]
  train_seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 101, 201]
  train_trajectories:
    - {seed: 11, trajectory: ../shared/data/kitti_poses/05.txt, sensors: [vlp16]}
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
steps_per_epoch: 250
validate_every: 1
time_limit_s: 1800
threads: 1
optim: {lr: 0.0001, decay: 0.9, decay_every: 5, min_lr: 0.00002}
seed: 0
device: auto
out: runs/lpd_light_cpu_scans_2sensors
