# A folder of JPEG/PNG frames: `seq=images seq.path=DIR seq.intrinsics='{fx: 600, fy: 600, cx: 319.5, cy: 239.5}'`.
# Frames in natural name order (or DIR/rgb/ when DIR holds none); an rgb.txt in DIR (`timestamp path`) gives
# the frames and their timestamps instead. No depth, no ground truth: runs report frames tracked, lost,
# re-initialisations and the plane drift figure.
name: images
path: ???                 # the folder of frames
intrinsics: null          # required: {fx, fy, cx, cy, [distortion: [k1, k2, p1, p2, k3]]} in pixels of the stored images
fps: 30.0                 # frame rate for timestamps when there is no rgb.txt (Hz)
label: null               # run-record label; null = the folder name
stride: 1                 # use every stride-th frame
first: 0                  # first frame
last: null                # stop before this frame; null = to the end
resize: null              # [width, height] to resize frames to (intrinsics follow); null = stored size
on_bad_frame: ${bad_frames}  # an unreadable frame: stop (raise) | skip (left out, counted); follows the run's bad_frames
