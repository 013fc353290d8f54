# seqlpd_exhaustive.yaml with the submap-trained LPD-Light that shipped before the scan-trained
# one (docs/learned.md). Make the file first, from the repository root:
#   mkdir -p runs/submap_weights
#   git show 8643957:seqlpd/assets/weights/lpd_light.pt > runs/submap_weights/lpd_light.pt
extends: seqlpd_exhaustive.yaml
name: seqlpd_lpd_light_exhaustive_submap_weights
descriptor:
  type: lpd_light
  params: {weights: runs/submap_weights/lpd_light.pt, remove_ground: true}
