# Regression gates (tests/test_regression_gates.py): a change that makes tracking worse than these fails.
#
# synthetic: `make test` runs each gate end to end (bench's pipeline, mapping off) on the first `frames` frames of
# a generated sequence, once per generator seed in `seeds` (seq.seed), and a gate holds when the MEDIAN over the
# seeds is at most its ceiling (ATE RMSE in metres: Sim(3) for depth=map, SE(3) for depth=sensor; a ratio gate:
# the median of ATE(variant) / ATE(same variant, mask=none)). One seed's monocular swing does not flake a gate; a
# regression on most seeds fails it. `measured:` holds the per-seed figures and their median when last measured.
# A gate may set its own `frames` (the balloon crosses the view only after ~50 frames: on 40 the mask has nothing
# to do) and `slow: true` (`make test-slow` only; `make test` runs the rest over all seeds in about 90 s on 2 cores).
# Ceilings: about 2x the median measured beside them. Re-measure (e.g. after a tracker change), then re-set them:
#   python -m dy3dgs.eval.gates            # prints every gate's per-seed figures, median and verdict
#   python -m dy3dgs.eval.gates --write    # ... and rewrites the `measured:` lines below (nothing else)
synthetic:
  frames: 40
  seeds: [0, 1, 2]
  gates:
    - name: fused+single_pass+map
      seq: synth_walking
      variant: {mask: fused, pose: single_pass, depth: map}
      ate_rmse_max_m: 0.011
      measured: {seeds: [0.0044, 0.0037, 0.0074], median: 0.0044, note: '2026-12-21, at e60757d (pixels leaving the view cut from the mask), 2-core CPU'}
    - name: fused+single_pass+sensor
      seq: synth_walking
      variant: {mask: fused, pose: single_pass, depth: sensor}
      slow: true
      ate_rmse_max_m: 0.007          # 0.017 before the rolling-shutter bending solve (median 0.0055 then)
      measured: {seeds: [0.0024, 0.0052, 0.0034], median: 0.0034, note: '2026-12-21, at e60757d (pixels leaving the view cut from the mask), 2-core CPU'}
    - name: fused+single_pass+map
      seq: synth_balloon
      variant: {mask: fused, pose: single_pass, depth: map}
      frames: 60
      ate_rmse_max_m: 0.011
      measured: {seeds: [0.0051, 0.0048, 0.0044], median: 0.0048, note: '2026-12-21, at e60757d (pixels leaving the view cut from the mask), 2-core CPU'}
    - name: fused+iterative+map
      seq: synth_balloon
      variant: {mask: fused, pose: iterative, depth: map}
      frames: 60
      slow: true
      ate_rmse_max_m: 0.014
      measured: {seeds: [0.0050, 0.0047, 0.0045], median: 0.0047, note: '2026-12-21, at e60757d (pixels leaving the view cut from the mask), 2-core CPU'}
    - name: fused+single_pass+map
      seq: synth_static          # the control: masking must not hurt a static scene
      variant: {mask: fused, pose: single_pass, depth: map}
      ate_rmse_max_m: 0.011
      measured: {seeds: [0.0041, 0.0039, 0.0074], median: 0.0041, note: '2026-12-21, at e60757d (pixels leaving the view cut from the mask), 2-core CPU'}
  # median over the seeds of ATE(variant) / ATE(same variant with mask=none), on the same frames
  ratios:
    - name: fused-vs-none+map
      seq: synth_balloon
      variant: {mask: fused, pose: single_pass, depth: map}
      frames: 60
      ratio_max: 0.5
      # strict xfail in tests/test_regression_gates.py (it errors once the gate holds again: then drop this line)
      known_failure: "since the tracker rework (track refinement, 24abe43..461dbc2; measured at 9d50ffe) mask=none
        tracks these clips about as well as fused (balloon 60 frames: ratios 0.97, 1.01, 3.84 - seed 2 is worse
        WITH the mask; walking 40: 1.06, 0.99, 0.41; box 60: 0.88, 0.68, 0.89): re-set this gate (a longer or more
        dynamic clip) or make the mask pay again"
      measured: {seeds: [1.0722, 1.0320, 0.7461], median: 1.0320, note: '2026-12-21, at e60757d (pixels leaving the view cut from the mask), 2-core CPU'}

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

# peers: ours beside DSO (preset 0) on the five generated scenes at 300 frames, 640x480, camera faults on, seeds
# 0-2 (results/peers.csv, from results/records/peers.jsonl; `make ablation experiment=peers` and its DSO repeats,
# see conf/experiment/peers.yaml). Mean over seeds of Sim(3) ATE (cm) over the frames each method tracked (DSO: the
# median of 3 repeats per seed), and frames tracked of 900. Not a `make test` gate (15 runs of 300 frames): the
# synthetic gates above hold our side of it on short clips; these are the figures a tracker change is judged by.
peers:
  measured_on: '2026-12-21, 2-core CPU, ours re-run at 6d7e08f (config 4c89e669: a run without a map no longer carries the map''s settings in its cell identity; the tracker''s code unchanged, every figure below the same to the printed digit on the same machine); before that at 3cf88c2 (config 2bb7356b: the fused mask''s depth_gate_spares_depth_cue key, inactive with depth=map, so no code change on this path since c881ff6; on this session''s machine, another CPU, 30 of the 39 runs are within 0.05 cm of c881ff6''s, 5 more within 0.07, and handheld walking seed 0 2.10 -> 1.50, seed 2 1.35 -> 1.77, static camera + person fast seed 2 0.51 -> 0.36 cm: the floating-point chaos of one monocular run), DSO 7b0c99f + compat patch (3 repeats per cell, 2026-12-21; tables take their median)'
  scenes:
    synth_walking:              {ours_ate_cm: 1.07, ours_tracked: 900, dso_ate_cm: 2.69, dso_tracked: 352}
    synth_balloon:              {ours_ate_cm: 1.38, ours_tracked: 900, dso_ate_cm: 4.13, dso_tracked: 363}
    synth_box:                  {ours_ate_cm: 0.79, ours_tracked: 900, dso_ate_cm: 1.40, dso_tracked: 803}
    synth_static_camera_person: {ours_ate_cm: 0.91, ours_tracked: 900, dso_ate_cm: 1.21, dso_tracked: 867}
    synth_static:               {ours_ate_cm: 0.61, ours_tracked: 900, dso_ate_cm: 0.62, dso_tracked: 852}
    # the real handheld camera path (conf/experiment/peers_handheld.yaml, results/records/peers_handheld.jsonl)
    synth_walking_handheld:     {ours_ate_cm: 1.52, ours_tracked: 900, dso_ate_cm: 1.66, dso_tracked: 882}
    synth_balloon_handheld:     {ours_ate_cm: 1.11, ours_tracked: 900, dso_ate_cm: 1.66, dso_tracked: 833}
    synth_box_handheld:         {ours_ate_cm: 1.23, ours_tracked: 900, dso_ate_cm: 1.04, dso_tracked: 583}
  # python -m dy3dgs.peers.side_by_side --pairs 5 seq=synth_box seq.seed=0 seq.frames=300 (quiet machine), --pairs 2 on the other four scenes (seed 0)
  tracking_fps_ratio_ours_over_dso: 0.86   # the peer table's at 6d7e08f (session 18, same machine as session 17): the median over five scene-seed timings, box 0.57 (5 pairs: 0.57, 0.67, 0.59, 0.55, 0.57), static 0.58, static camera + person 0.86, walking 1.36, balloon 1.60 (each: median ours FPS over median DSO FPS of its pairs); box now counts once, which alone moves the median from 0.79, nothing got faster. Before: 0.79, the peer table's over six scene-seed timings at 3cf88c2 / 863f05b on session 17's slower machine (2026-12-21): walking 1.30, balloon 1.74 (DSO loses and re-initialises there), static camera + person 0.95, static 0.64, box 0.63 and 0.57; box: per pair 0.63, 0.57, 0.56, 0.61, 0.62 tracking (ours 16.3-18.1 FPS, DSO 26.8-29.2) and 0.60, 0.65 at 863f05b; at c881ff6 on the earlier machine 0.72: per pair 0.67, 0.77, 0.68, 0.61, 0.80 tracking (ours 28.9-32.7 FPS, DSO 40.1-47.6); before: 0.65 at e60757d (2026-12-21, config 7299cbae): per pair 0.43, 0.68, 0.69 tracking (median 0.68; ours 16.8-28.1 FPS, DSO 36.1-41.4; the first pair ran slow); at 06fedfd 0.67
