# @package _global_
# Peers on a real camera path: the three dynamic handheld scenes replayed along the real 12 s handheld trajectory
# of ../shared/data/real/handheld_trajectory/ (camera faults on, 300 frames of 640x480, monocular), ours against
# DSO preset 0, over three generator seeds. The sequences are labelled synth_<scene>_handheld so that the peer
# table keeps them apart from the generator's own camera paths. Run from the repository root (the path is
# relative to it), ours once, DSO in three repeats (median in the table):
#   DY3DGS_RECORDS=records/peers_handheld make ablation experiment=peers_handheld OVERRIDES=method=dy3dgs
#   DY3DGS_RECORDS=records/peers_handheld make ablation experiment=peers_handheld repeats=3 OVERRIDES=method=dso
seq:
  frames: 300
  label: synth_${seq.preset}_handheld
  knobs:
    trajectory: ../shared/data/real/handheld_trajectory/groundtruth.txt
save_figures: false
mapping:
  enabled: false   # does not change the trajectory; the table is about tracking
hydra:
  sweeper:
    params:
      method: dy3dgs,dso
      seq: synth_walking,synth_balloon,synth_box
      seq.seed: 0,1,2
