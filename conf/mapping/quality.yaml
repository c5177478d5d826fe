# Sharper maps at about 1.7x the mapping time of `default`: more Adam steps per keyframe (measured with the mapper
# alone on generated walking, seed 10: +0.5 dB held-out static PSNR at 320x240 for 20 instead of 12 steps without
# the error-weighted views; results/mapping/README.md). Use: mapping=quality.
defaults:
  - default
  - _self_

iterations: 20                # Adam steps per new keyframe
