# @package _global_
# Masks with a network depth: mask=none/flow/depth/fused with each depth source, monocular with mapping (the
# defaults otherwise), 150 frames of the three high-dynamic scenes over held-out generator seeds 100-102: out of
# the depth network's training seeds (1000-1199), the tracker tables' (0-2) and its tuning seeds (10, 11). The
# seeds are the outer axis, so a sweep cut short still has every scene and mask for its first seeds. Keep its
# records apart, then write results/depth_network/mask_ablation.{md,csv} from them:
#   DY3DGS_RECORDS=records/depth_mask_ablation make ablation experiment=depth_mask_ablation
#   python -m dy3dgs.depth.mask_ablation records/depth_mask_ablation --out results/depth_network
# The committed table (records in results/records/depth_mask_ablation.jsonl, written from them with
# `python -m dy3dgs.depth.mask_ablation results/records/depth_mask_ablation.jsonl --out results/depth_network`) ran
# depth=learned on every cell and depth=map with mask=flow,fused (a command-line value replaces the axis of the
# same name):
#   DY3DGS_RECORDS=records/depth_mask_ablation make ablation experiment=depth_mask_ablation OVERRIDES=depth=learned
#   DY3DGS_RECORDS=records/depth_mask_ablation make ablation experiment=depth_mask_ablation \
#       OVERRIDES="depth=map mask=flow,fused"
seq:
  frames: 150
save_figures: false
hydra:
  sweeper:
    params:
      seq.seed: 100,101,102
      seq: synth_walking,synth_balloon,synth_box
      depth: learned,map
      mask: none,flow,depth,fused
