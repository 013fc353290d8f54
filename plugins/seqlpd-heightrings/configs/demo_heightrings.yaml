# Height rings, single frame, on seqlpd's built-in simulated drive (the `seqlpd demo` world):
#   seqlpd run plugins/seqlpd-heightrings/configs/demo_heightrings.yaml --out results
extends: demo_single_frame.yaml
name: demo_heightrings
descriptor:
  type: height_rings
  params: {num_rings: 16, num_bins: 8, max_range: 60.0, max_height: 8.0}
