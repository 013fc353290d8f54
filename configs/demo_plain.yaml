# demo.yaml without Scan Context's lateral variants: the plain descriptor of Kim and Kim
# (IROS 2018), for the comparison in docs/matching.md.
extends: demo.yaml
name: demo_plain_scancontext
descriptor:
  type: scancontext
  params: {num_rings: 20, num_sectors: 60, max_range: 80.0, sensor_height: 2.0,
           lateral_offsets: []}
