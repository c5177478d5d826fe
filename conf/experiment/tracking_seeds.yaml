# @package _global_
# The tracking target on six generator seeds: fused vs flow-only vs the static-world baseline, monocular with
# mapping, on the three high-dynamic scenes. Monocular ATE has heavy tails (one seed of three can swing a scene's
# mean by half), so the "fused at most half of none" check is read here as well as in the three-seed table.
#   DY3DGS_RECORDS=records/tracking_seeds make ablation experiment=tracking_seeds launcher=parallel
#   python -m dy3dgs.report.seeds records/tracking_seeds --out results/seeds_tracking.md
save_figures: false
hydra:
  sweeper:
    params:
      seq: synth_walking,synth_balloon,synth_box
      mask: none,flow,fused
      seq.seed: 0,1,2,3,4,5
