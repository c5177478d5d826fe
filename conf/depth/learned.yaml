# The compact depth network trained here (dy3dgs train depth), aligned per frame to the map's points (S_n).
name: learned
weights: null                   # checkpoint path; null = the committed dy3dgs/depth/network/weights/depth_net.pt
threads: null                   # torch threads for inference; null = leave torch's setting
fit_shift: true                 # fit scale and shift of the disparity (false: scale only)
max_depth_m: 50.0               # aligned depths beyond this become 0 (unknown)
min_reference_pixels: 500       # fewest map pixels for a fresh fit; below it the last fit is reused
bootstrap_median_depth_m: 1.0   # median depth of frames before the first fit (monocular gauge); null = return None
