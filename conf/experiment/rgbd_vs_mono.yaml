# @package _global_
# With sensor depth the tracker must be at least as accurate as monocular (issue 15): ours at its defaults with
# depth=map (monocular) and depth=sensor (RGB-D) on the five generated scenes, the peer table's 300 frames and
# generator seeds. RGB-D runs are scored SE(3)-aligned (their scale is metric); `ate_rmse_sim3_m` scores both
# Sim(3)-aligned, the like-for-like figure.
#   DY3DGS_RECORDS=records/rgbd_vs_mono make ablation experiment=rgbd_vs_mono launcher=parallel
#   make export-records RECORDS=records/rgbd_vs_mono EXPERIMENT=rgbd_vs_mono
#   python -m dy3dgs.report.seeds results/records/rgbd_vs_mono.jsonl --metric ate_rmse_sim3_m --out results/rgbd_vs_mono.md
save_figures: false
seq:
  frames: 300
mapping:
  enabled: false   # does not change the trajectory; the comparison is about tracking
hydra:
  sweeper:
    params:
      depth: map,sensor
      seq: synth_walking,synth_balloon,synth_box,synth_static_camera_person,synth_static
      seq.seed: 0,1,2
