# The former default (until issue 13): 160x120 mapping, window views only, cheap and blurry (mapper alone on
# generated walking, seed 10: 22.65 dB held-out static PSNR against 26.46 dB for `default`; results/mapping/tuning.md).
# For slow machines and speed comparisons (benchmarks/bench_mapping.py times it beside the default). Use: mapping=low.
defaults:
  - default
  - _self_

resolution: [160, 120]
past_views: 0
error_weighted_views: false
max_gaussians: 30000
seed_depth_margin: 0.1
