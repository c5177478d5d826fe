# @package _global_
# Peers: ours against DSO (preset 0, dy3dgs/peers/dso.py) on the five generated scenes, 300 frames of 640x480
# (TUM layout), monocular, each method at its defaults, over three generator seeds. DSO is not deterministic
# (threads): its cells are repeats and the tables take their median; ours is deterministic and runs once per
# cell. So run the sweep, then add DSO's repeats 1 and 2 (cells already complete are not run again):
#   make dso                                             # once: builds dso_dataset (or set DY3DGS_DSO)
#   DY3DGS_RECORDS=records/peers make ablation experiment=peers
#   DY3DGS_RECORDS=records/peers make ablation experiment=peers repeats=3 OVERRIDES=method=dso
# The FPS ratio is not read from these cells (the sweep's cells run at different times): it comes from
# `python -m dy3dgs.peers.side_by_side`, which times both methods one after the other in one process.
seq:
  frames: 300
save_figures: false
mapping:
  enabled: false   # the Gaussian map does not feed the tracker (render_fill_below: 0), so the trajectory is the same;
                   # it halves the sweep, and ours' cells share their configuration with the side-by-side timing runs
hydra:
  sweeper:
    params:
      method: dy3dgs,dso
      seq: synth_walking,synth_balloon,synth_box,synth_static_camera_person,synth_static
      seq.seed: 0,1,2
