# m2dp.yaml with the sequence measured in metres: SeqSLAM steps 4 m apart along the poses
# (ds: 5 steps, a 20 m window, at any frame spacing; partial sequences down to 2 steps),
# candidates from each query's 50 nearest entries. Recent frames stay excluded by 50 frames,
# the evaluation's gap. Settings chosen on the demo drive (seed 7) and a drive along KITTI 05
# (seed 11); figures on other seeds: docs/matching.md.
extends: m2dp.yaml
name: m2dp_metres
matcher:
  type: seqslam
  params: {ds: 5, vmin: 0.8, vmax: 1.2, vstep: 0.1, contrast_window: 0, min_length: 2,
           exclude_recent: 50, spacing: 4.0, max_frames: 60}
search:
  mode: nearest
  top_k: 50
  spread: 2
