# Sharper maps at about 1.7x the mapping time of `default`: 20 instead of 12 Adam steps per keyframe (not
# re-measured at the final defaults; results/mapping/README.md). Use: mapping=quality.
defaults:
  - default
  - _self_

iterations: 20                # Adam steps per new keyframe
