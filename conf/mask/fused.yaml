# The paper's Dynamic Mask Fusion: K-means objects over candidate pixels, Bayesian posterior per object.
name: fused
threshold: 0.95        # posterior T above which an object is dynamic, in (0, 1)
prior: 0.5             # P(M=1) of a candidate object
stay: 0.99             # P(a moving object still moves in the next frame): the temporal filter (~3 s of motion at 30 Hz)
flow_sharpness: 3.0    # Beta shape a of the flow cue's likelihood
depth_sharpness: 3.0   # Beta shape a of the depth cue's likelihood
flow_static_sharpness: 6.0    # Beta shape b of the flow cue's likelihood on static objects
depth_static_sharpness: 12.0  # ... of the depth cue's (it stays cleanly off static parts)
flow_miss: 0.2         # how often the flow cue misses a moving object entirely (motion along the ray)
depth_miss: 0.6        # how often the depth cue misses one (motion across the view)
soft_factor: 0.6       # candidates: flow residual above this fraction of the F_m threshold (or in D_m)
objects: null          # fixed K-means k, or null to choose 1..max_objects by silhouette
max_objects: 4         # largest k tried
max_samples: 1500      # candidate pixels K-means sees (subsampled)
min_object_frac: 0.002 # objects smaller than this fraction of the image are dropped
segment_overlap: 0.5   # snap to depth segments the mask covers at least this much (0 = off)
network_segment_overlap: 0.0   # the same with a network depth: 0 = shrink by halo_px instead (its edges are blurred)
halo_px: 4             # without dense depth: shrink the mask by this many px (the flow's halo)
texture_percentile: 50 # flow evidence weighs fully at this percentile of the frame's texture, less below (null = off)
depth_gate_rel: 0.25   # unsnapped observed depth (a network's): drop object pixels farther than the object by this fraction (0 = off)
depth_gate_per_object: true  # ... each K-means object of a connected region against its own depth (false: the region
                       # as one, which cut a walker touching a nearer ball away whole; results/mask_exit_margin.md)
texture_tempered_flow: network  # temper each object's flow evidence by its mean texture weight (plain walls,
                       # ceilings): never | network (the depth cue works from a network's depth) | always
depth_gate_spares_depth_cue: true  # the depth gate never cuts pixels both cues flag (a farther person touching a nearer one)
split_by_region: network  # cut K-means objects along the connected candidate regions: never | network | always
                       # (network only: with the flow cue alone, or a sensor's depth, it moved ATE either way on the
                       # tuning seeds and cost 4 cm on one; results/mask_region_objects.md)
flow: {}               # options of the flow cue (conf/mask/flow.yaml keys)
depth: {}              # options of the depth cue (conf/mask/depth.yaml keys)
seed: 0                # candidate subsampling and K-means initialisation, added to the run's seed (seed + repeat)
