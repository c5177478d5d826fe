# The paper's single pass: one masked PnP-RANSAC + Huber refinement per frame.
name: single_pass
grid_step: 4            # pixel spacing of sampled static correspondences
max_points: 1200        # at most this many correspondences per solve
ransac_px: 1.5          # RANSAC inlier threshold (px at the processing resolution)
ransac_iterations: 100  # RANSAC hypotheses
huber_px: 1.0           # Huber corner of the Gauss-Newton refinement (px)
min_inliers: 40         # fewer inliers = failed solve (tracking-loss candidate)
min_inlier_ratio: 0.25  # lower inlier ratio = failed solve
min_map_points: 40      # map correspondences needed to solve against the map
map_ransac_px: 2.0      # RANSAC threshold for map correspondences (px)
seed: 0                 # RNG seed of the correspondence thinning, added to the run's seed (seed + repeat)
motion_prior_px: null    # motion prior of the map solve: a change of translation whose image motion at the map
                         # points' median depth is this many px costs as much as one point 1 px off (null = none;
                         # 0.1: handheld jitter down to DSO's, ATE not, plain scenes 7-25 % worse: results/motion_prior.md)
motion_prior_rotation_px: null  # ... and the same for a change of rotation (null = none)
