# @package _global_
# Ours beside DSO under a faster camera: the five generated scenes rendered at 150 frames, the same camera path
# at twice the speed per frame (larger flow, stronger motion blur; where our monocular start used to fail:
# results/init_guards.md), on the reported seeds 0-2. Its scenes are labelled *_fast so that they stand apart
# from the 300-frame cells in the peer table.
#   DY3DGS_RECORDS=records/peers_fast make ablation experiment=peers_fast launcher=parallel
#   make export-records RECORDS=records/peers_fast EXPERIMENT=peers_fast && make tables
seq:
  frames: 150
  label: synth_${seq.preset}_fast
save_figures: false
mapping:
  enabled: false   # does not change the trajectory; the table is about tracking
hydra:
  sweeper:
    params:
      method: dy3dgs,dso
      seq: synth_walking,synth_balloon,synth_box,synth_static_camera_person,synth_static
      seq.seed: 0,1,2
