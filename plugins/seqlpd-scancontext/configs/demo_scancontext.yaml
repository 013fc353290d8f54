# Scan Context end to end on seqlpd's built-in simulated drive (the `seqlpd demo` world):
#   seqlpd run plugins/seqlpd-scancontext/configs/demo_scancontext.yaml --out results
extends: demo.yaml
name: demo_scancontext
descriptor:
  type: scancontext
  params: {num_rings: 20, num_sectors: 60, max_range: 80.0, sensor_height: 2.0}
matcher:
  type: scancontext
  params: {exclude_recent: 50, num_candidates: 10}
search:
  mode: exhaustive
