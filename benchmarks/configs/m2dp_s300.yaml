# configs/m2dp.yaml on the held-out simulated world 300 (docs/learned.md, paper pipeline).
extends: ../../configs/m2dp.yaml
name: demo_m2dp_s300
dataset:
  type: sim
  params: {route: demo, seed: 300}
