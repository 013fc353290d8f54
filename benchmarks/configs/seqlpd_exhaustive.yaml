# configs/seqlpd.yaml with every earlier frame searched instead of two K-means clusters
# (docs/learned.md, paper pipeline): what the coarse-to-fine search costs in max F1.
extends: ../../configs/seqlpd.yaml
name: seqlpd_lpd_light_exhaustive
search: {mode: exhaustive}
