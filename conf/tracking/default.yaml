# Tracker settings (keyword arguments of dy3dgs.tracking.tracker.Tracker).
keyframe_every: 10          # frames between keyframes (>= 1)
ba_window: 7                # keyframes in the local bundle adjustment (>= 2; the oldest is held fixed; 4 = the paper's
                            # minimum: 7 measured better over tuning seeds 10-13, walking 4.06 -> 2.11 cm mean)
bundle_adjustment: true     # run local bundle adjustment at keyframes
ba_iterations: 10           # solver evaluations per bundle adjustment
ba_max_points: 1200         # map points per bundle adjustment (random subset; 600 with the 4-window)
ba_huber_px: 1.5            # Huber corner of the bundle adjustment (px)
ba_anchor_px_per_m: 50.0    # RGB-D: prior pulling BA points to their sensor depth (px per metre)
ba_birth_anchors: true      # BA also holds fixed the older keyframes where the window's points were first seen
ba_fixed_monocular: 2       # monocular: oldest keyframes held fixed in BA (2 fixes the window's scale gauge). Tuning
                            # seeds 10-13, 1 -> 2 (cm): static camera + person 1.39 -> 1.14, walking 1.02 -> 1.11,
                            # balloon 0.97 -> 1.01, box 1.02 -> 1.01, static 0.64 -> 0.67; real handheld path (10/11):
                            # walking 1.50 -> 1.37, balloon 1.13 -> 1.00, box 1.29 -> 1.16 (real camera motion is what
                            # unseen sequences have)
process_width: 320          # front-end resolution (frames are downsized to it)
process_height: 240         # null keeps the frame's aspect ratio
cell_px: 8                  # one point track per cell of this size (px)
splat_px: 2                 # half-size of each map point's square in the map depth (px)
init_min_flow_px: 6.0       # two-view initialisation waits for this median track motion (px)
init_min_parallax_deg: 1.0  # ... and this median triangulation angle (degrees)
init_max_direction_spread_deg: 45.0  # ... and halves of its tracks agreeing on the translation direction to this (deg;
                            # null = no test) ...
init_restart_below: 150     # ... and restarts from the current frame when fewer of its tracks are left (0 = never).
                            # Both on (vs off), tuning seeds 10-13 + handheld 10/11, mean over 8 scenes: 300 frames
                            # 1.06 -> 1.02 cm; 150 frames (twice the camera speed) 1.76 -> 0.84 cm, walking 7.92 ->
                            # 1.30 (starts 30-96 deg off the true direction, or none; tune_seeds.sh, TUNE_FRAMES)
max_rotation_deg: 20.0      # a larger rotation between consecutive frames is a tracking failure
max_step_factor: 6.0        # a translation step this many times the recent median is a failure
reinit_after: 3             # consecutive failures before a monocular map is rebuilt
min_map_points: 80          # fewer tracked map points trigger an early keyframe
ego_guess: ransac           # ego-motion guess for the masks: ransac | constant_velocity
ego_ransac_px: 1.0          # inlier threshold of the ego-motion guess (px)
ego_map_ransac_px: 2.0      # ... on the map tracks, monocular (1.0 measured worse on 6 of 8 tuning scenes)
ego_map_ransac_px_measured: 1.0  # ... with measured depth (sensor, network), where the first keyframe's tracks serve
                            # too (2.0 and the dense flow's guess until the second keyframe: RGB-D tuning seeds
                            # 10-13 + handheld 10/11, mean cm 0.84 -> 0.82 walking, 0.41 -> 0.34 static camera
                            # + person, 0.73 -> 0.67 handheld walking, none worse by more than 0.01; Sim(3),
                            # scripts/tune_seeds.sh NAME depth=sensor before and after, tune_compare.py --sim3)
ego_tight_refit: rgbd       # re-fit the guess on what it explains to a quarter of that (a mover's pull at 1 px):
                            # rgbd | always | never (tuning seeds: RGB-D better on all five scenes, monocular mixed)
pose_mask_dilate_px: 4      # dynamic mask grown by this many px before the pose solve
use_map_tracks: true        # pose from static map points + flow-chained tracks (frame-to-map)
triangulation_min_deg: 1.0  # smallest triangulation angle of a new monocular map point (degrees)
init_motion_px: 0.0         # two-view init: drop points off their track by > this px in a frame in between (0 = off; 3 = tried)
init_still_after: 60        # monocular: no two-view start after this many frames (2 s; 10 bent the real robot clip,
                            # m3dgr_dynamic01, which stands still for 46 frames: plane drift 0.0045 -> 0.098) and ...
init_still_px: 1.5          # ... the tracks moved < this (px, median; a still camera) or ...
init_turn_px: 0.15          # ... a pure rotation explains them to this (px; a turning camera): unit-depth start
init_rotation_ratio: 0.01   # no two-view start where a pure rotation explains the tracks to this fraction of their
                            # motion (a degenerate essential matrix; turning test 0.002, real starts 0.05-0.16)
reacquire_below: 200        # monocular: below this many tracked map points, re-find map points whose tracks died (0 = off;
                            # a person close in front empties the map and forced re-initialisations, which reset the
                            # scale: tuning seeds 10-13 walking 3.35 -> 1.02 cm mean, handheld walking 2.19 -> 1.50)
reacquire_when_thin: true   # ... and also while the map is thin (below thin_map_below): people crossing the walking
                            # scene thin its map, and the thin-map rule's new points had kept it above 200, so the
                            # hidden points were never revived. Tuning seeds 10-13, the rule without -> with this
                            # and the margin below (cm, results/turning_paths.md): walking 1.50 -> 1.07, balloon
                            # 1.10 -> 0.97, handheld box 0.82 -> 0.75; COST: handheld walking 1.32 -> 1.57,
                            # handheld balloon 0.76 -> 0.94
triangulate_every_frame: false  # monocular: triangulate new points every frame, not only at keyframes
thin_map_below: 400         # monocular: while fewer map points than this are tracked (0 = never), triangulate at
                            # every frame and accept ... A fast turn sweeps the map out of view (TUM walk_rpy: ~1,050
                            # points -> 43-81 in a strip) and the poses solved on the strip never let new tracks
                            # pass the 1 deg test. Tuning seeds 10-13, 0 -> 400 (cm, results/turning_paths.md): walk_rpy
                            # box 12.7 -> 7.6, static 7.3 -> 2.4, walking 12.4 -> 13.5; handheld box 1.25 -> 0.82,
                            # walking 1.63 -> 1.32, balloon 0.91 -> 0.76; static camera + person 1.17 -> 0.73; box,
                            # static, balloon level; COST: walking 1.05 -> 1.50 (every seed worse; 1.07 with
                            # reacquire_when_thin and the margin below)
thin_map_min_deg: 0.5       # ... rays meeting at this angle (degrees) instead of triangulation_min_deg (both changes
                            # made everywhere instead cost 20-86 % on four of the five plain scenes)
thin_map_mask_margin_px: 8  # ... except tracks within this many px of the grown dynamic mask, which keep 1 deg: a mover's
                            # parallax passes the smaller angle before the wall's (null: no exception; 0: the mask's
                            # rim only). Static camera + person, tuning seeds 10-13: null 1.16 -> 8 0.79 cm (seed 12
                            # 2.24 -> 0.69; results/turning_paths.md)
render_fill_below: 0.0      # Gaussian-map render fills the map depth when points cover less of the view (0 = never:
                            # measured no more accurate than the point fill, at 28 % of the tracking FPS) ...
render_fill_tolerance: 0.05 # ... scaled to the points, and only when it agrees with them (MAD of log depth ratio)
point_fill_levels: 4        # holes of the map depth up to ~2^levels px from a map point are interpolated (0 = off)
rolling_shutter_s: 0.0      # the camera's top-to-bottom readout time (s; 0 = global shutter): tracked positions are
                            # corrected for the rotation over their row's readout before the pose solve
                            # and in bundle adjustment (dy3dgs/tracking/rolling_shutter.py). A camera property,
                            # like its calibration. Off: 0.02 (the generator's readout) helps smooth scenes (box
                            # 1.01 -> 0.83 cm on the tuning seeds) but loses on walking and every handheld replay
                            # (results/rolling_shutter.md). KNOWN FAULT: told a readout close to the frame interval
                            # (0.028-0.033 s at 30 Hz) tracking breaks (box tuning seed 10: 7-22 cm, frames lost,
                            # maps rebuilt; results/rolling_shutter_long_readout.md); leave it at 0 for such cameras.
                            # KNOWN FAULT 2: along the real TUM walking_xyz path even the true 0.02 breaks it (22.5 /
                            # 22.8 cm against 7.3 / 4.0 without; its rotation-only correction from the neighbouring
                            # frames' rates, results/tum_paths.md); the default auto estimate does better there
rolling_shutter_estimate: auto # auto | sensor | always | pose | never: solve each frame's bending (rotation over its
                            # readout) with its pose from the map tracks and unbend keyframe observations in BA
                            # with it; needs no readout time (a rolling_shutter_s above takes its place).
                            # sensor: with a depth sensor's depth only, where the tuning seeds gained on 7 of 8
                            # scenes (handheld box 0.55 -> 0.26 cm; walking 0.82 -> 0.92). Monocular it loses
                            # 15-30 % where people walk and on the real M3DGR clip; with the depth network it
                            # gains on the handheld paths and loses on the smooth ones (results/rolling_shutter_notes.md).
                            # pose: every frame's bending corrects its own pose only; bundle adjustment stays unbent
                            # (monocular tuning seeds, with its stricter gate below: 4-8 % better on the mean with
                            # the generator's rolling shutter, level with a global shutter, but 17 % worse plane drift
                            # on the real M3DGR clip). auto (the default since session 22): sensor with a depth
                            # sensor, pose monocular, never with the depth network. Why the default: along the real
                            # TUM fr3 camera paths (faster, more turning), monocular, it took the mean over 9
                            # path-scene cells from 14.4 to 8.8 cm (tuning seeds; DSO about as far off as the old
                            # default; results/tum_paths.md)
rolling_shutter_prior_rad: 0.0001 # least width of the bending's zero-mean prior (rad); its width is the
                            # recent steps' median rotation
rolling_shutter_significance: null # a bending is kept where it lowers the fit's cost by this many residual variances
                            # (null: 16 where keyframes hand it to BA, 64 in pose mode, where 16 lost 2-12 % with
                            # a global shutter)
mask_colour_band_px: 3      # the dynamic mask carried into a frame has its boundary band (this many px either side)
                            # re-labelled by the frame's colours (masks/colour_refine.py; 0 = off) ...
mask_colour_iterations: 2   # ... this many times
seed: 0                     # RNG seed (point subsets), added to the run's seed (seed + repeat)
track_refinement:           # re-measure the flow-chained tracks against the latest keyframe (pyramidal LK)
  enabled: true
  window_px: 11             # LK window side (px at the refinement resolution; 15 measured no better, at 2.5x the cost)
  levels: 2                 # pyramid levels above the base
  max_correction_px: 3.0    # a track further than this from its chained position has slipped: dropped
  backward_px: 0.5          # forward-backward disagreement above this (processing px): slipped
  full_resolution: true     # measure on the frame's own resolution (finer than the processing one)
  iterations: 10            # LK iterations per pyramid level at most ...
  epsilon_px: 0.03          # ... or until its step is below this (px at the refinement resolution)
  backward_every_frame: true  # forward-backward check on every frame (false: on keyframes only, where tracks
                            # become BA observations; ~10 % faster, measured 3-8 % worse ATE on all five scenes)
  exposure_tolerance: 0.05  # a current image brighter or darker than its keyframe by more than this gain (median of
                            # the tracks' 9x9 patches) is scaled to the keyframe's exposure before LK (null = never)
