# @package _global_
# Every mask (with the static-world baseline) x pose update on the five generated sequences, monocular, with
# mapping, over three generator seeds (the tables show the mean of the three; single monocular cells swing by
# centimetres, and concurrent mapping makes even one seed vary a little from run to run): the table results/
# records for this machine. About 15 minutes on 2 cores.
#   make ablation experiment=synthetic launcher=parallel && make tables
hydra:
  sweeper:
    params:
      seq: synth_walking,synth_balloon,synth_box,synth_static_camera_person,synth_static
      mask: none,flow,depth,fused
      pose: single_pass,iterative
      seq.seed: 0,1,2
