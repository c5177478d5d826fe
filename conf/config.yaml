# dy3dgs run recipe: one sequence through one variant of the tracker and mapper.
# Every group below is one axis of the ablation; `python bench.py mask=flow pose=iterative seq=bonn_balloon2`.
defaults:
  - method: dy3dgs            # dy3dgs (ours) | dso (a peer: conf/method/, dy3dgs/peers/; `make dso` builds it)
  - seq: synth_walking        # what to run on (conf/seq/); the default is generated on first use
  - flow: dis                 # optical flow backend
  - depth: map                # depth source: sensor | map | depth_anything_v2
  - mask: fused               # dynamic mask: none | flow | depth | fused
  - pose: single_pass         # pose update: single_pass | iterative
  - tracking: default         # keyframes, bundle adjustment, processing resolution
  - loss: paper               # rendering loss: paper | uniform | static_only | no_depth
  - renderer: cpu             # rasterizer: torch | cpu | gsplat
  - mapping: default          # Gaussian map optimisation
  - override hydra/job_logging: disabled
  - _self_

# Where real datasets live (one folder per sequence, as the publishers unpack them).
data_root: ${oc.env:DY3DGS_DATA,data}
# Where generated synthetic sequences are cached.
cache_dir: ${oc.env:DY3DGS_CACHE,${oc.env:HOME,.}/.cache/dy3dgs}
# The table every run appends its row to; `make tables` reads it.
records_dir: ${oc.env:DY3DGS_RECORDS,records}
# The run's seed is seed + repeat: every stochastic component (tracker, pose, mask, mapper) adds it to its own
# `seed` key, so repeats of a cell are different runs (dy3dgs/run_config.py).
seed: 0
# Repeat index of this run within a sweep cell (sweeps set it).
repeat: 0
# What to do with frames that cannot be read: skip (counted in metrics as skipped_frames) | stop
bad_frames: stop
# Write the run's plots and renders (turn off in quick sweeps).
save_figures: true
# Runs timed side by side in one process share this id (dy3dgs.peers.side_by_side); null otherwise.
timing_group: null

hydra:
  run:
    dir: outputs/runs/${now:%Y-%m-%d_%H-%M-%S}_${hydra:runtime.choices.seq}
  sweep:
    dir: outputs/sweeps/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra:job.num}
  job:
    chdir: false
