# The seed paper's Bonn RGB-D Dynamic table, as published. Values: ATE RMSE in cm on keyframes; null = "-".
#
# Source: Mingrui Li et al., "Dy3DGS-SLAM: Monocular 3D Gaussian Splatting SLAM for Dynamic Environments",
# arXiv:2506.05965v1 (2025), TABLE I. Transcribed from a text copy of the paper (found with the project's
# `search` tool); check against the PDF before quoting.
# In that text copy the NICE-SLAM, Co-SLAM and ESLAM cells of mv_box1, mv_box2 and Avg. come out merged and
# shifted; the paper prints them as NICE-SLAM 21.2 / 31.9 / 44.1, Co-SLAM 38.3 / 70.0 / 46.3, ESLAM
# 12.4 / 17.7 / 31.4 (mv_box1 / mv_box2 / Avg.), entered here as printed. Co-SLAM's and ESLAM's Avg. are the means
# of their rows; NICE-SLAM's printed 44.1 is not (its six cells average 50.1): kept as printed, like the TUM
# table's averages that differ from their rows.
table: bonn
title: "Tracking performance on Bonn RGB-D Dynamic (ATE RMSE [cm], keyframes)"
source:
  title: "Dy3DGS-SLAM: Monocular 3D Gaussian Splatting SLAM for Dynamic Environments"
  authors: "Mingrui Li, Yiming Zhou, Hongxing Zhou, Xinggang Hu, Florian Roemer, Hongyu Wang, Ahmad Osman"
  url: "https://arxiv.org/abs/2506.05965"
  table: "TABLE I: Tracking performance on BONN-RGB-D (ATE RMSE [cm])"
metric: ate_rmse_kf_cm
lower_is_better: true
columns:
  - {paper: "ballon", sequence: bonn_balloon}
  - {paper: "ballon2", sequence: bonn_balloon2}
  - {paper: "ps_track", sequence: bonn_person_tracking}
  - {paper: "ps_track2", sequence: bonn_person_tracking2}
  - {paper: "mv_box1", sequence: bonn_moving_nonobstructing_box}
  - {paper: "mv_box2", sequence: bonn_moving_nonobstructing_box2}
rows:
  - {method: "ORB-SLAM3", group: "Traditional SLAM methods", values: [5.8, 17.7, 70.7, 77.9, 3.1, 3.7], avg: 29.8}
  - {method: "Droid-SLAM", group: "Traditional SLAM methods", values: [5.4, 4.6, 21.3, 46.0, 8.9, 5.9], avg: 15.4}
  - {method: "DynaSLAM", group: "Traditional SLAM methods", values: [3.0, 3.0, 6.1, 7.8, 4.9, 3.9], avg: 4.8}
  - {method: "ReFusion", group: "Traditional SLAM methods", values: [17.5, 25.4, 28.9, 46.3, 30.2, 17.9], avg: 27.7}
  - {method: "DytanVO", group: "Traditional SLAM methods", values: [6.3, 3.1, 3.5, 9.0, 5.5, 6.1], avg: 5.6}
  - {method: "NICE-SLAM", group: "NeRF or 3DGS based SLAM methods", values: [80.3, 66.8, 54.9, 45.3, 21.2, 31.9], avg: 44.1}
  - {method: "Co-SLAM", group: "NeRF or 3DGS based SLAM methods", values: [28.8, 20.6, 61.0, 59.1, 38.3, 70.0], avg: 46.3}
  - {method: "ESLAM", group: "NeRF or 3DGS based SLAM methods", values: [22.6, 36.2, 48.0, 51.4, 12.4, 17.7], avg: 31.4}
  - {method: "NID-SLAM", group: "NeRF or 3DGS based SLAM methods", values: [3.7, 2.8, 10.0, 14.7, 6.9, 4.2], avg: 7.1}
  - {method: "SplaTAM", group: "NeRF or 3DGS based SLAM methods", values: [231.9, 126.4, 27.8, 53.1, 63.7, 73.6], avg: 96.1}
  - {method: "Dy3DGS-SLAM", group: "NeRF or 3DGS based SLAM methods", input: monocular, values: [4.5, 1.9, 5.6, 6.4, 5.2, 3.8], avg: 4.5}
