# DSO (Direct Sparse Odometry; Engel et al., TPAMI 2018), the classic static-world monocular odometry, as a peer:
# it reads the sequence through our readers and is scored by our evaluation (dy3dgs/peers/dso.py). Our pipeline's
# groups (flow, mask, pose, tracking, mapping, ...) do not apply to it. Not deterministic: sweep it with repeats.
#   make dso && python bench.py method=dso seq=synth_box seq.frames=300
name: dso
binary: ${oc.env:DY3DGS_DSO,null}  # dso_dataset program; null = ${cache_dir}/dso/build/bin/dso_dataset (`make dso`)
preset: 0                   # 0: 2000 points, full resolution, no real-time enforcing; 2: 800 points at 424x320
mode: 1                     # 1: no photometric calibration (ours have none); 0 needs DSO's photometric files
timeout_s: 1800             # the program is killed after this many seconds (a failed run)
timestamp_tolerance_s: 0.001  # DSO prints timestamps to 15 significant digits: map each to our frame within this
extra_args: []              # further dso_dataset arguments, e.g. [start=10, end=200]
scratch_dir: null           # where its input folder (links/PNGs, calib.txt, times.txt) is made; null = the temp dir
keep_scratch: false         # keep that folder after the run (for debugging)
