# Flow-only mask F_m: residual between observed flow and the camera's own (ego) flow.
name: flow
k_sigma: 3.0          # robust standard deviations (1.4826 MAD) above the median residual
floor_px: 1.0         # smallest threshold in pixels at the processing resolution
relative: 0.05        # extra threshold per pixel of observed flow magnitude (fraction)
open_px: 3            # opening kernel (px): removes speckle
close_px: 7           # closing kernel (px): fills small holes
min_area_frac: 0.002  # blobs smaller than this fraction of the image are dropped
model_selection: inliers  # before any pose: homography vs fundamental matrix by inlier count (inliers) or GRIC (gric;
                      # finds movers a near-still camera's fundamental matrix explains, but the start did worse with
                      # it on the tuning seeds: results/mask_colour_refine.md)
exit_margin_px: 3.0   # pixels whose expected position in the next frame lies outside the image shrunk by this margin
                      # (px) are cut from the mask, not from the pose's exclusion: their content left the view (null =
                      # keep them; tuning seeds: IoU +0.01 to +0.05 monocular, ATE level; results/mask_exit_margin.md)
