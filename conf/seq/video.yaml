# A video file OpenCV decodes: `seq=video seq.path=FILE seq.intrinsics='{fx: 600, fy: 600, cx: 319.5, cy: 239.5}'`.
# No depth, no ground truth: runs report frames tracked, lost, re-initialisations and the plane drift figure.
name: video
path: ???                 # the video file
intrinsics: null          # required: {fx, fy, cx, cy, [distortion: [k1, k2, p1, p2, k3]]} in pixels of the video frames
fps: null                 # frame rate for timestamps (Hz); null = the container's
label: null               # run-record label; null = the file name without its suffix
stride: 1                 # use every stride-th frame
first: 0                  # first frame
last: null                # stop before this frame; null = to the end
resize: null              # [width, height] to resize frames to (intrinsics follow); null = stored size
on_bad_frame: ${bad_frames}  # an undecodable frame: stop (raise) | skip (left out, counted); follows the run's bad_frames
