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
      measured: {seeds: [0.0030, 0.0035, 0.0140], median: 0.0035, note: '2026-12-25, at 85c7e0e (session 24: reacquire while thin, mover margin; against d141e6c walking seed 2 0.0105 -> 0.0140 on these 40 frames, the others within 0.0005, the balloon ratio 0.51 -> 0.46), 2-core CPU'}
    - name: fused+single_pass+sensor
      seq: synth_walking
      variant: {mask: fused, pose: single_pass, depth: sensor}
      slow: true
      ate_rmse_max_m: 0.007          # 0.017 before the rolling-shutter bending solve (median 0.0055 then)
      measured: {seeds: [0.0024, 0.0052, 0.0034], median: 0.0034, note: '2026-12-25, at 85c7e0e (session 24: reacquire while thin, mover margin; against d141e6c walking seed 2 0.0105 -> 0.0140 on these 40 frames, the others within 0.0005, the balloon ratio 0.51 -> 0.46), 2-core CPU'}
    - name: fused+single_pass+map
      seq: synth_balloon
      variant: {mask: fused, pose: single_pass, depth: map}
      frames: 60
      ate_rmse_max_m: 0.011
      measured: {seeds: [0.0039, 0.0060, 0.0032], median: 0.0039, note: '2026-12-25, at 85c7e0e (session 24: reacquire while thin, mover margin; against d141e6c walking seed 2 0.0105 -> 0.0140 on these 40 frames, the others within 0.0005, the balloon ratio 0.51 -> 0.46), 2-core CPU'}
    - name: fused+iterative+map
      seq: synth_balloon
      variant: {mask: fused, pose: iterative, depth: map}
      frames: 60
      slow: true
      ate_rmse_max_m: 0.014
      measured: {seeds: [0.0038, 0.0061, 0.0032], median: 0.0038, note: '2026-12-25, at 85c7e0e (session 24: reacquire while thin, mover margin; against d141e6c walking seed 2 0.0105 -> 0.0140 on these 40 frames, the others within 0.0005, the balloon ratio 0.51 -> 0.46), 2-core CPU'}
    - name: fused+single_pass+map
      seq: synth_static          # the control: masking must not hurt a static scene
      variant: {mask: fused, pose: single_pass, depth: map}
      ate_rmse_max_m: 0.011
      measured: {seeds: [0.0026, 0.0032, 0.0074], median: 0.0032, note: '2026-12-25, at 85c7e0e (session 24: reacquire while thin, mover margin; against d141e6c walking seed 2 0.0105 -> 0.0140 on these 40 frames, the others within 0.0005, the balloon ratio 0.51 -> 0.46), 2-core CPU'}
  # median over the seeds of ATE(variant) / ATE(same variant with mask=none), on the same frames
  ratios:
    - name: fused-vs-none+map
      seq: synth_balloon
      variant: {mask: fused, pose: single_pass, depth: map}
      frames: 60
      ratio_max: 0.5
      # It was a known failure (a strict xfail) from the tracker rework (24abe43..461dbc2) to session 24: mask=none
      # tracked these clips about as well as fused (at 9d50ffe balloon 60 frames 0.97, 1.01, 3.84; at d141e6c 1.15,
      # 0.51, 0.33). Since the reacquisition while thin (85c7e0e) it holds again, narrowly (seed 0 is still worse WITH
      # the mask): a change that takes the median above 0.5 fails it.
      measured: {seeds: [1.2080, 0.4604, 0.3361], median: 0.4604, note: '2026-12-25, at 85c7e0e (session 24: reacquire while thin, mover margin; against d141e6c walking seed 2 0.0105 -> 0.0140 on these 40 frames, the others within 0.0005, the balloon ratio 0.51 -> 0.46), 2-core CPU'}

# real: `make test-slow`, only for sequences present under the data root. The ceiling of each sequence is
# tolerance_factor x the paper's published keyframe ATE of `method` for it (conf/published/<table>.yaml), for the
# full method, monocular.
real:
  tolerance_factor: 2.0
  method: Dy3DGS-SLAM
  tables: [tum, bonn]
  variant: {mask: fused, pose: single_pass, depth: map}

# mapping: the mapper's own gates (tests/mapping/test_mapping_gates.py, dy3dgs.eval.map_gates). The mapper alone on
# the first `frames` frames of a generated sequence (at `resolution`), a keyframe every `keyframe_every` frames with
# its ground-truth pose, dynamic mask and sensor depth, the default mapping settings in sync mode; scored on the
# static pixels of the held-out frames between the keyframes, at their ground-truth poses. A gate holds when the
# MEDIAN over `seeds` reaches its floor: `psnr_min_db` (held-out PSNR with `loss`) or `gain_min_db` (PSNR with
# loss=paper minus loss=uniform: the dynamic-aware loss must keep the people out of the static map). Floors: about
# 1.5 dB under the measured median (PSNR), about half of it (gain). `measured_db:` holds the figures when last
# measured; re-measure after a mapper change:
#   python -m dy3dgs.eval.map_gates            # prints every gate's per-seed figures, median and verdict
#   python -m dy3dgs.eval.map_gates --write    # ... and rewrites the `measured_db:` lines below (nothing else)
mapping:
  frames: 60
  keyframe_every: 10
  resolution: [320, 240]
  seeds: [0, 1, 2]
  gates:
    - name: heldout_psnr_paper
      seq: synth_walking
      loss: paper
      psnr_min_db: 23.5             # about 1.5 dB under the median measured beside it
      measured_db: {seeds: [25.10, 23.81, 24.96], median: 24.96, note: '2026-12-25, session 25, at 50c9b23''s mapper (conf/mapping/default.yaml unchanged), 2-core CPU'}
    - name: paper_over_uniform
      seq: synth_walking
      gain_min_db: 3.5              # about half the median measured beside it (the issue asks +2 dB)
      measured_db: {seeds: [7.44, 5.18, 9.65], median: 7.44, note: '2026-12-25, session 25, at 50c9b23''s mapper (conf/mapping/default.yaml unchanged), 2-core CPU'}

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
  measured_on: '2026-12-25 (session 24), 2-core CPU, ours re-run at 97c0708 (reacquire_when_thin: true and thin_map_mask_margin_px: 8, the defaults since f64c02e / b7b1c17, plus bit-identical speed-ups; config 174992ff; walking 1.35 -> 0.93, balloon 1.23 -> 1.01, static camera + person 0.83 -> 0.76, handheld walking 1.05 -> 1.25, handheld balloon 0.82 -> 0.72, handheld box 0.85 -> 0.76, box and static level; results/turning_paths.md); before that 2026-12-25 (session 23), ours re-run at e206180 (thin_map_below: 400, the default since then; config 78545ff4; another install of the numeric libraries than before, under which box and static, where the rule never fires, gave the same means); before that 2026-12-22, ours re-run at c53b291 (rolling_shutter_estimate: auto, the default since 2533a7f; config c997ff1f; the fast clips at 2533a7f / 199be20, their checkouts with comment-only edits uncommitted); before that at 5a6286b (the tracker''s compiled loops: the same figures to the printed digit, on the tuning seeds too; config 4c89e669, the table labels the merged row by the fast clips'' eafd22e6), before that at 6d7e08f (config 4c89e669: a run without a map no longer carries the map''s settings in its cell identity); before that at 3cf88c2 (config 2bb7356b; on session 17''s machine, another CPU, 30 of the 39 runs are within 0.05 cm of c881ff6''s, 5 more within 0.07, and handheld walking seed 0 2.10 -> 1.50, seed 2 1.35 -> 1.77, static camera + person fast seed 2 0.51 -> 0.36 cm: the floating-point chaos of one monocular run), DSO 7b0c99f + compat patch (3 repeats per cell from the sweep plus those of the FPS pairs; tables take their median: walking seed 0 moved 0.94 -> 4.27 cm with the 2 repeats of session 19, DSO''s own spread there is 1.9 cm)'
  scenes:
    synth_walking:              {ours_ate_cm: 0.93, ours_tracked: 900, dso_ate_cm: 3.88, dso_tracked: 314}
    synth_balloon:              {ours_ate_cm: 1.01, ours_tracked: 900, dso_ate_cm: 4.20, dso_tracked: 345}
    synth_box:                  {ours_ate_cm: 0.71, ours_tracked: 900, dso_ate_cm: 1.42, dso_tracked: 803}
    synth_static_camera_person: {ours_ate_cm: 0.76, ours_tracked: 900, dso_ate_cm: 1.21, dso_tracked: 867}
    synth_static:               {ours_ate_cm: 0.48, ours_tracked: 900, dso_ate_cm: 0.62, dso_tracked: 852}
    # the real handheld camera path (conf/experiment/peers_handheld.yaml, results/records/peers_handheld.jsonl)
    synth_walking_handheld:     {ours_ate_cm: 1.25, ours_tracked: 900, dso_ate_cm: 1.66, dso_tracked: 882}
    synth_balloon_handheld:     {ours_ate_cm: 0.72, ours_tracked: 900, dso_ate_cm: 1.66, dso_tracked: 833}
    synth_box_handheld:         {ours_ate_cm: 0.76, ours_tracked: 900, dso_ate_cm: 1.04, dso_tracked: 583}
  # python -m dy3dgs.peers.side_by_side --pairs 3 seq=synth_box seq.seed=0 seq.frames=300 (quiet machine), --pairs 1 on the other eight scene-seed pairs
  tracking_fps_ratio_ours_over_dso: 1.18   # session 24 at 85c7e0e, 3 pairs on each of the nine scene-seed pairs, machine otherwise quiet: box seeds 0 / 1 / 2 0.94 / 1.46 / 1.03, static 1.01 / 1.18 / 0.92, static camera + person 1.25, walking 2.18, balloon 2.78 (range 0.92-2.78; the per-pair median gives 1.20; ours 27.6-49.3 FPS, DSO 14.6-48.9; results/BENCHMARKS.md). Before that the same session at 85c7e0e with 1 pair on eight of them: (13 bit-identical speed-ups: ours alone 1.07x on box, 1.23x on static camera + person, results/BENCHMARKS.md), machine otherwise quiet: box seeds 0 / 1 / 2 1.07 (3 pairs: 0.96, 1.12, 0.95; ratio of the median FPS, the table's rule) / 1.41 / 0.97, static 0.78 / 0.93 / 0.96, static camera + person 1.26, walking 2.07, balloon 1.69 (range 0.78-2.07); with the per-pair median on box seed 0 the median over the nine is 0.97: level with DSO, not clearly above. Before: 0.97 in session 23 at e206180 (the thin-map rule), machine otherwise quiet: box seeds 0 / 1 / 2 0.84 (3 pairs: 0.80, 0.85, 0.84; ours 33.6-35.3 tracking FPS, DSO 40.3-42.0) / 1.28 / 0.95, static 0.80 / 0.97 / 0.70, static camera + person 1.32, walking 1.66, balloon 1.25 (range 0.70-1.66). Ours ran at 31.7-38.3 tracking FPS on all nine, DSO at 21.2-45.6: the ratios move with DSO (slower where it loses frames), and box seed 0 and static seeds 0 and 2 still miss. Before: 0.86 in session 22 at c53b291 (auto: the bending solve per frame), machine otherwise quiet: box seeds 0 / 1 / 2 0.78 (3 pairs: 0.74, 0.80, 0.78) / 1.31 / 0.71, static 0.86 / 0.76 / 0.80, static camera + person 1.16, walking 2.11, balloon 1.91 (seed 0, 1 pair each; range 0.71-2.11). Before: 0.94 the peer table's after session 19 (compiled loops, 1.25x tracking FPS on box against 714c7ac back to back): the median over nine scene-seed timings, box seeds 1 / 2 1.10 / 0.80 and static seeds 1 / 2 0.94 / 0.91 (1 pair each at 425ab33, the same tracker as 5a6286b) beside seed 0 of all five scenes at 5a6286b, which alone gave 1.24x: the median over the five scenes' latest side-by-side timings (the table now counts each scene and seed once, its latest group), box 0.75 (5 pairs: 0.81, 0.78, 0.72, 0.78, 0.79), static 0.76, static camera + person 1.24, walking 2.15, balloon 1.70 (each: median ours FPS over median DSO FPS of its pairs). Where DSO tracks the whole sequence (box, static) ours is still at 0.75x. Before: 0.86 at 6d7e08f (session 18, same machine): box 0.57 (5 pairs: 0.57, 0.67, 0.59, 0.55, 0.57), static 0.58, static camera + person 0.86, walking 1.36, balloon 1.60; 0.79 over six timings at 3cf88c2 / 863f05b (box counted twice); at c881ff6 on an earlier, faster machine 0.72 (box: 0.67, 0.77, 0.68, 0.61, 0.80); 0.65 at e60757d; 0.67 at 06fedfd
