# Regression gates (tests/test_regression_gates.py): a change that makes tracking worse than these fails.
#
# synthetic: `make test` runs each gate end to end (bench's pipeline, mapping off) on the first `frames` frames of
# a generated sequence. Ceilings are ATE RMSE in metres (Sim(3) for depth=map, SE(3) for depth=sensor), set about
# 1.5-2x above the figure measured when the gate was written (in the comment, 2026-12-12, 2-core CPU), so
# platform noise passes and a real regression does not.
#   measured with: python bench.py -m seq=synth_walking,synth_balloon,synth_static mask=fused
#                  pose=single_pass,iterative depth=map,sensor seq.frames=90 mapping.enabled=false
synthetic:
  frames: 90
  gates:
    - {seq: synth_walking, name: fused+single_pass+map, variant: {mask: fused, pose: single_pass, depth: map},
       ate_rmse_max_m: 0.05}     # measured 0.095; third session 0.015 (the point-filled map depth; the ceiling,
                                 # 3x, leaves room for monocular's chaos: its ATE swings 2-3x between generator seeds)
    - {seq: synth_walking, name: fused+single_pass+sensor, variant: {mask: fused, pose: single_pass, depth: sensor},
       ate_rmse_max_m: 0.04}     # measured 0.021; third session 0.019
    - {seq: synth_balloon, name: fused+single_pass+map, variant: {mask: fused, pose: single_pass, depth: map},
       ate_rmse_max_m: 0.04}     # measured 0.017; third session 0.015
    - {seq: synth_balloon, name: fused+iterative+map, variant: {mask: fused, pose: iterative, depth: map},
       ate_rmse_max_m: 0.06}     # measured 0.027; third session 0.015
    - {seq: synth_static, name: fused+single_pass+map, variant: {mask: fused, pose: single_pass, depth: map},
       ate_rmse_max_m: 0.05}     # measured 0.023, third session 0.011 (the control: masking must not hurt a static scene)
  # ATE(variant) <= ratio_max x ATE(same variant with mask=none), on the same frames
  ratios:
    - {seq: synth_balloon, name: fused-vs-none+map, variant: {mask: fused, pose: single_pass, depth: map},
       ratio_max: 0.5}           # measured 0.017 / 0.071 = 0.25; third session 0.015 / 0.064 = 0.23

# real: `make test-slow`, only for sequences present under the data root. The ceiling of each sequence is
# tolerance_factor x the paper's published keyframe ATE of `method` for it (conf/published/<table>.yaml), for the
# full method, monocular.
real:
  tolerance_factor: 2.0
  method: Dy3DGS-SLAM
  tables: [tum, bonn]
  variant: {mask: fused, pose: single_pass, depth: map}

# tracker_scenes: the tracker's own gates (tests/tracking/test_tracking_targets.py), on the two ray-cast
# box-room sequences of tests/tracking/box_room_scene.py (RGB-D, 45 frames at 320x240, seconds each).
tracker_scenes:
  sequences:
    one_sphere:                  # a large textured sphere (about 20% of the view) crossing 2 m in front
      fused_ate_max_m: 0.03      # measured 0.016 m (se3); none 0.114 m, flow 0.015 m, depth 0.091 m (second session: fused 0.015)
      fused_over_none_max: 0.5   # ATE(fused) / ATE(none): measured 0.14
      fused_iou_min: 0.85        # measured 0.98 (flow 0.85, depth 0.09); second session 0.96
    two_spheres:                 # plus a second sphere moving diagonally away from the camera
      fused_ate_max_m: 0.03      # measured 0.017 m; none 0.148 m (second session: fused 0.015, flow 0.015)
      fused_over_none_max: 0.5   # measured 0.11
      fused_iou_min: 0.7         # measured 0.79 (flow 0.72, depth 0.06); second session 0.80
  # The fused mask must beat both single cues' IoU by at least this margin on every sequence above.
  iou_margin: 0.02
  # Monocular (depth=map) on one_sphere must initialise and stay below this Sim(3) ATE.
  mono_ate_max_m: 0.15        # measured 0.033 m (Sim(3), 60 frames)
