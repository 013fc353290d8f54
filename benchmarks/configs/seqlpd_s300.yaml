# configs/seqlpd.yaml on the held-out simulated world 300 (docs/learned.md, paper pipeline).
extends: ../../configs/seqlpd.yaml
name: seqlpd_lpd_light_s300
dataset:
  type: sim
  params: {route: demo, seed: 300}
