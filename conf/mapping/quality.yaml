# Sharper maps at about 1.7x the mapping time of `default`: 20 instead of 12 Adam steps per keyframe (not
# re-measured at the final defaults; results/mapping/README.md). Use: mapping=quality.
defaults:
  - default
  - _self_

iterations: 20                # Adam steps per new keyframe
keep_up_min_iterations: 20    # ... every one of them, also in a concurrent run, where the mapper then falls behind
                              # and keeps a backlog as views only (the behaviour before keep_up); at the run's end the
                              # optimisation in flight still stops at once, and the last keyframe gets its 20
