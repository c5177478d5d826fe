# @package _global_
# Map quality in full runs: loss=paper against loss=uniform, monocular default (estimated poses and masks, mapping
# on), 300 frames of the three high-dynamic scenes on the tuning seed 10, figures on. One records folder per
# configuration; results/mapping/make_full_runs.py then writes <name>.json/.md and the ghosting figures (drawn
# from each run's map.ply and trajectory.txt) from the records:
#   DY3DGS_RECORDS=records/full_runs_tuning_fill make ablation experiment=full_runs \
#       OVERRIDES=mapping.fill_holes_at_finish=true
#   python results/mapping/make_full_runs.py records/full_runs_tuning_fill --name full_runs_tuning_fill
# The end-to-end FPS against tracking only: the walking cell once more without mapping, after the mapped cells
# (the summary puts a run without map outputs beside the loss=paper run of its scene and seed):
#   DY3DGS_RECORDS=records/full_runs_tuning make ablation experiment=full_runs
#   DY3DGS_RECORDS=records/full_runs_tuning make ablation experiment=full_runs \
#       OVERRIDES="seq=synth_walking loss=paper mapping.enabled=false save_figures=false"
# Other seeds or settings are command-line values, which replace the axis of the same name (OVERRIDES=seq.seed=0,1,2;
# OVERRIDES="loss=paper mapping=low" with --no-figures for the former default).
seq:
  frames: 300
save_figures: true
hydra:
  sweeper:
    params:
      seq: synth_walking,synth_balloon,synth_box
      seq.seed: 10
      loss: paper,uniform
