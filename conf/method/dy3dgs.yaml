# Ours: the Dy3DGS-SLAM pipeline, configured by the other groups (flow, depth, mask, pose, tracking, mapping...).
name: dy3dgs
