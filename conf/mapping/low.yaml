# The former default (until issue 13): 160x120 mapping, cheap and blurry (about 3 dB below `default` on held-out
# static pixels of the generated scenes; results/mapping/README.md). For slow machines and speed comparisons
# (benchmarks/bench_mapping.py times it beside the default). Use: mapping=low.
defaults:
  - default
  - _self_

resolution: [160, 120]
seed_stride: 2
seed_size: 0.5
iterations: 12
