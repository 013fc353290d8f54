# configs/m2dp_single_frame.yaml on the held-out simulated world 300 (docs/learned.md, paper pipeline).
extends: ../../configs/m2dp_single_frame.yaml
name: demo_single_s300
dataset:
  type: sim
  params: {route: demo, seed: 300}
