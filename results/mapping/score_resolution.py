"""Score one run's map on 30 frames spread over the sequence (ground-truth static pixels, the run's estimated
poses) at the frames' own resolution and at half of it, to see what scoring a 320x240 map at 640x480 costs.

Run:  python results/mapping/score_resolution.py RUN_DIR SEQUENCE_DIR OUT.json
(the frames are held_out_indices without excluding keyframes, so the full-resolution figure is close to, not
equal to, the run's psnr_static_heldout)
"""
import sys, json, os, numpy as np, torch, cv2
from scipy.spatial.transform import Rotation as R
from dy3dgs.mapping.ply import read_ply
from dy3dgs.mapping.render.cpu_renderer import CpuRenderer
from dy3dgs.mapping.views import held_out_indices
from dy3dgs.data.tum import TumSequence
from dy3dgs.eval.images import psnr
torch.set_num_threads(2)
run = sys.argv[1]
seq = TumSequence(sys.argv[2])
gt = seq.ground_truth()
g = read_ply(run + "/map.ply")
means = torch.from_numpy(g["means"]); quats = torch.nn.functional.normalize(torch.from_numpy(g["quats"]), dim=-1)
scales = torch.from_numpy(np.exp(g["log_scales"])); op = torch.sigmoid(torch.from_numpy(g["opacity_logits"])); col = torch.from_numpy(g["colors"]).clamp(0, 1)
traj = np.loadtxt(run + "/trajectory.txt")
m = json.load(open(run + "/metrics.json"))
kf_idx = []
r = CpuRenderer()
def render(T, W, H):
    K = seq.intrinsics.resized(W, H).K.astype(np.float32).copy(); K[0,2]+=.5; K[1,2]+=.5
    vm = torch.from_numpy(np.linalg.inv(T).astype(np.float32))[None]
    with torch.no_grad():
        c, a, _ = r.rasterize(means, quats, scales, op, col, vm, torch.from_numpy(K)[None], W, H, render_mode="RGB")
    return np.clip(c[0].numpy() * 255 + 0.5, 0, 255).astype(np.uint8)
times = seq.timestamps()
idx = held_out_indices(len(seq), kf_idx, 30)
full, half = [], []
for i in idx:
    j = int(np.argmin(np.abs(traj[:, 0] - times[i])))
    t = traj[j]; T = np.eye(4); T[:3, :3] = R.from_quat(t[4:8]).as_matrix(); T[:3, 3] = t[1:4]
    f = seq.frame(i); static = ~gt.mask_for(i)
    full.append(psnr(render(T, seq.intrinsics.width, seq.intrinsics.height), f.rgb, static))
    w2, h2 = seq.intrinsics.width // 2, seq.intrinsics.height // 2
    small_rgb = cv2.resize(f.rgb, (w2, h2), interpolation=cv2.INTER_AREA)
    small_static = cv2.resize(static.astype(np.uint8), (w2, h2), interpolation=cv2.INTER_NEAREST).astype(bool)
    half.append(psnr(render(T, w2, h2), small_rgb, small_static))
W, H = seq.intrinsics.width, seq.intrinsics.height
record = {"run": run, "sequence": sys.argv[2], "frames": [int(i) for i in idx],
          "psnr_static_heldout_in_run": m["psnr_static_heldout"],
          f"psnr_static_at_{W}x{H}": float(np.mean(full)), f"psnr_static_at_{W // 2}x{H // 2}": float(np.mean(half)),
          "command": "python results/mapping/score_resolution.py " + " ".join(sys.argv[1:]),
          "load_average_1min": os.getloadavg()[0]}
open(sys.argv[3], "w").write(json.dumps(record, indent=2) + "\n")
print(json.dumps(record, indent=2))
