# The compact depth network trained here (dy3dgs train depth), aligned per frame to the map's points (S_n).
name: learned
weights: null                   # checkpoint path; null = the committed dy3dgs/depth/network/weights/depth_net.pt
threads: 1                      # torch threads for inference (null = leave torch's setting). 1: the tracker's other
                                # work and the mapper share 2 cores, and under load 2 threads took 612 ms a frame
                                # against 8.8 ms with 1 (results/depth_network/README.md)
fit_shift: true                 # fit scale and shift of the disparity (false: scale only)
max_depth_m: 50.0               # aligned depths beyond this become 0 (unknown)
min_reference_pixels: 500       # fewest map pixels for a fresh fit; below it the last fit is reused
bootstrap_median_depth_m: 1.0   # median depth of frames before the first fit (monocular gauge); null = return None
