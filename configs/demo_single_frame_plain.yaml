# demo_single_frame.yaml without Scan Context's lateral variants, for the comparison in
# docs/matching.md.
extends: demo_single_frame.yaml
name: demo_single_frame_plain_scancontext
descriptor:
  type: scancontext
  params: {num_rings: 20, num_sectors: 60, max_range: 80.0, sensor_height: 2.0,
           lateral_offsets: []}
