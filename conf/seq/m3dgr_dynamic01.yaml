# Real footage: M3DGR Dynamic01, frames 0-599 (RealSense D435i colour, 640x480 JPEG, a wheeled robot driving and
# turning on a flat floor among people walking close in front). No depth, no ground truth: runs report frames
# tracked, lost, re-initialisations and the plane drift figure (the robot's camera centres lie on a plane).
# Read in place from the shared real-data folder (set DY3DGS_REAL_DATA to move it); see its README.md.
name: images
path: ${oc.env:DY3DGS_REAL_DATA,../shared/data/real}/m3dgr_dynamic01
intrinsics:               # the dataset's own calibration (config/m3dgr/avia_camera.yaml of its Coco-LIC baseline)
  fx: 607.79773
  fy: 607.83527
  cx: 328.79773
  cy: 245.53322
fps: 30.0                 # unused: rgb.txt numbers the frames at an assumed 30 Hz (the source has no timestamps)
label: m3dgr_dynamic01    # run-record label
stride: 1                 # use every stride-th frame
first: 0                  # first frame
last: null                # stop before this frame; null = to the end
resize: null              # [width, height] to resize frames to (intrinsics follow); null = stored size
on_bad_frame: ${bad_frames}  # an unreadable frame: stop (raise) | skip (left out, counted); follows the run's bad_frames
