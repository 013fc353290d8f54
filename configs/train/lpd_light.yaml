# LPD-Light with the paper's recipe shape: lazy quadruplet, 2 positives / 18 negatives,
# Adam 5e-5 x 0.9^(epoch//5) floored at 1e-5, 4096-point submaps. Needs a GPU for a
# useful number of epochs (one step costs seconds on 2 CPU cores).
architecture: lpd_light
model: {output_dim: 256}
data:
  source: sim
  route: demo          # revisits in both directions; procedural walks may never revisit
  frames: 0
  train_seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  val_seeds: [202]     # 300-302 stay unseen for benchmarks/table1.py
  runs: 2
  stride: 5.0
  num_points: 4096
loss: {kind: quadruplet, margin1: 0.5, margin2: 0.2, positive: closest}
positives: 2
negatives: 18
hard_negatives: 10
epochs: 20
device: auto
out: runs/lpd_light
