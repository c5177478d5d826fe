# Gaussian map optimisation (dy3dgs/mapping/mapper.py). Defaults tuned on generator seeds 10 and 11 (issue 13,
# results/mapping/README.md): the tracking resolution, error-weighted views and one older view per step.
enabled: true                 # false: tracking only, no map (depth=map then has nothing to read)
concurrent: true              # run the mapper in its own worker thread beside tracking (false: inline, deterministic)
iterations: 12                # Adam steps per new keyframe
window: 4                     # latest keyframes optimised together
views_per_iteration: 1        # keyframes rendered per step: newest + random others of the window (0 = all);
                              # 1: the newest on even steps, another window keyframe on odd ones
past_views: 1                 # random keyframes older than the window added per step, so the map does not forget
past_view_scale: 1.0          # ... rendered at this fraction of the mapping resolution (1 = full)
resolution: [320, 240]        # mapping resolution [width, height] (null = the frames' own)
seed_stride: 2                # new Gaussians on every n-th pixel (per axis) of unexplained static pixels
seed_size: 0.5                # sigma of a new Gaussian, in units of the seed spacing at its depth
seed_alpha_threshold: 0.5     # a pixel is unexplained where the rendered alpha is below this
seed_depth_margin: 0.3        # ... or where the keyframe surface is this much (relative) in front of the map's
                              # (0.3: monocular depth is 10-30 % off; a smaller margin re-seeds over the map)
dynamic_aware: null           # seed static pixels only and prune Gaussians on moving objects (null: as the loss
                              # says; loss=uniform is mask-blind, so it maps moving objects too: the no-mask ablation)
mask_dilate_px: 1             # grow the keyframe's dynamic mask by this many mapping pixels (estimated masks miss rims)
mask_dilate_px_measured_depth: 6  # ... or this many where the keyframe depth is measured (sensor, network): a missed
                              # person pixel then keeps its depth and floats as a ghost (null: as above; 6: +0.3 to
                              # +1.4 dB held-out on six RGB-D tuning runs, results/mapping/rgbd_mask_dilation_seeds.md)
seed_dynamic: false           # also seed dynamic pixels (flagged born_dynamic, then pruned: the paper's depth = inf)
fallback_depth_m: 2.0         # seed depth at finish for a keyframe without depth where the map renders none (a run
                              # whose map never got depth); during the run such a keyframe seeds nothing
init_opacity: 0.8             # opacity of new Gaussians
lr_means: 0.003               # Adam learning rates: positions (m)
lr_log_scales: 0.01           # log-scales
lr_quats: 0.002               # rotations (quaternion components)
lr_opacity: 0.1               # opacity logits
lr_colors: 0.05               # colour logits
densify_grad_threshold: 0.0008  # clone/split Gaussians whose mean position gradient exceeds this ...
densify_max_fraction: 0.05    # ... the hottest first, growing the map by at most this share per keyframe
densify_split_ratio: 0.02     # split (not clone) when the largest axis exceeds this times the median scene depth
max_gaussians: 50000          # hard cap on the map size
prune_min_opacity: 0.02       # prune Gaussians more transparent than this
prune_scale_ratio: 0.3        # prune Gaussians larger than this times the median scene depth
prune_dynamic_ratio: 0.6      # prune Gaussians seen on dynamic pixels (or floating in front of the static surface)
                              # in at least this share of the keyframes that saw them ...
prune_min_dynamic_hits: 2     # ... and at least this many times
prune_min_contribution_px: 0.0  # prune hidden Gaussians: total blending weight (pixels) below this ...
prune_hidden_streak: 2        # ... in each of the latest this many keyframe renders that had them in view
occlusion_tolerance: 0.1      # a Gaussian farther than the keyframe depth by this (relative) is occluded there
nan_lr_factor: 0.5            # learning rates are multiplied by this after each non-finite recovery
fill_holes_at_finish: true    # at finish(), seed every keyframe's still-unexplained static pixels (holes left where
                              # a concurrent mapper that fell behind optimised no keyframe; one render per keyframe)
carve_at_finish: true         # ... then remove Gaussians floating in front of the measured static surface of the
                              # keyframes (sensor or network depth; dynamic-aware maps only): the fill seeded every
                              # keyframe's missed person pixels at their depth, a trail of ghosts (README.md)
final_iterations: 0           # extra steps over all keyframes at finish() (not counted in mapping_ms_per_kf)
coalesce_backlog: true        # concurrent: keyframes queued behind newer ones are kept as views, not seeded/optimised
keep_up: true                 # concurrent: a keyframe's optimisation ends early once a newer keyframe waits (after
                              # keep_up_min_iterations steps) or tracking has ended (at once; the run's last keyframe
                              # after keep_up_min_iterations), so the mapper follows tracking instead of skipping
                              # keyframes and keeping the run waiting at its end (results/mapping/keep_up.md)
keep_up_min_iterations: 6     # ... the fewest steps a keyframe gets before it yields
train_crop: null              # [width, height] random crop of a view rendered per step (null: the whole view):
                              # full-resolution detail at a crop's cost
error_weighted_views: true    # pick window / past views with probability ~ their last loss (steps go where the error is)
exposure_compensation: false  # per-keyframe affine colour (gain, bias per channel) applied to the render in the loss
depth_loss_on_map_depth: false  # the depth term L_d also on keyframes whose depth is the tracker's own map (depth=map:
                              # interpolated points, no measurement; true costs 1.1-2.0 dB held-out, depth_loss.md)
lr_exposure: 0.01             # Adam learning rate of those gains (log) and biases
torch_threads: 1              # torch.set_num_threads for the process (null: leave it); 1 leaves a core to tracking
seed: 0                       # random view picks and splits, added to the run's seed (seed + repeat)
