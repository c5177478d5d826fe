# @package _global_
# Flow-only vs fused mask, monocular with mapping, over three generator seeds of the three high-dynamic scenes:
# single cells swing a lot in monocular, so mask and tracking changes are judged on this, not on one run.
# Keep its records apart from the main table's, and add the real handheld trajectory for the robustness check:
#   DY3DGS_RECORDS=records/mask_seeds make ablation experiment=mask_seeds launcher=parallel
#   DY3DGS_RECORDS=records/mask_seeds_handheld make ablation experiment=mask_seeds launcher=parallel \
#       OVERRIDES=+seq.knobs.trajectory=../shared/data/real/handheld_trajectory/groundtruth.txt
#   python -m dy3dgs.report.seeds records/mask_seeds      # per-seed table and means
save_figures: false
hydra:
  sweeper:
    params:
      seq: synth_walking,synth_balloon,synth_box
      mask: flow,fused
      seq.seed: 0,1,2
