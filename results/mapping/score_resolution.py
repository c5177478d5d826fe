"""Score one run's map on 30 frames spread over the sequence (ground-truth static pixels, the run's estimated
poses) at the frames' own resolution and at half of it, to see what scoring a 320x240 map at 640x480 costs.

Run:  python results/mapping/score_resolution.py RUN_DIR SEQUENCE_DIR OUT.json
(the frames are held_out_indices without excluding keyframes, so the full-resolution figure is close to, not
equal to, the run's psnr_static_heldout)
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import cv2
import numpy as np
import torch

FRAMES = 30


def main(run: str, sequence_dir: str, out: str) -> dict:
    from dy3dgs.data.tum import TumSequence
    from dy3dgs.eval.images import psnr
    from dy3dgs.eval.trajectory_io import read_tum_trajectory
    from dy3dgs.mapping.mapper import _renderer_K
    from dy3dgs.mapping.ply import renderable_from_ply
    from dy3dgs.mapping.render.cpu_renderer import CpuRenderer
    from dy3dgs.mapping.views import held_out_indices

    torch.set_num_threads(2)
    sequence = TumSequence(sequence_dir)
    truth = sequence.ground_truth()
    g = renderable_from_ply(Path(run) / "map.ply")
    trajectory = read_tum_trajectory(Path(run) / "trajectory.txt")
    metrics = json.loads((Path(run) / "metrics.json").read_text())
    renderer = CpuRenderer()
    W, H = sequence.intrinsics.width, sequence.intrinsics.height

    def render(T_wc: np.ndarray, w: int, h: int) -> np.ndarray:
        viewmat = torch.from_numpy(np.linalg.inv(T_wc).astype(np.float32))[None]
        with torch.no_grad():
            colors, _, _ = renderer.rasterize(g["means"], g["quats"], g["scales"], g["opacities"], g["colors"],
                                              viewmat, _renderer_K(sequence.intrinsics.resized(w, h))[None], w, h,
                                              render_mode="RGB")
        return np.clip(colors[0].numpy() * 255 + 0.5, 0, 255).astype(np.uint8)

    times = sequence.timestamps()
    frames = held_out_indices(len(sequence), [], FRAMES)
    full, half = [], []
    for i in frames:
        T_wc = trajectory.poses[int(np.argmin(np.abs(trajectory.timestamps - times[i])))]
        frame, static = sequence.frame(i), ~truth.mask_for(i)
        full.append(psnr(render(T_wc, W, H), frame.rgb, static))
        small_rgb = cv2.resize(frame.rgb, (W // 2, H // 2), interpolation=cv2.INTER_AREA)
        small_static = cv2.resize(static.astype(np.uint8), (W // 2, H // 2), interpolation=cv2.INTER_NEAREST) > 0
        half.append(psnr(render(T_wc, W // 2, H // 2), small_rgb, small_static))
    record = {"run": run, "sequence": sequence_dir, "frames": [int(i) for i in frames],
              "psnr_static_heldout_in_run": metrics["psnr_static_heldout"],
              f"psnr_static_at_{W}x{H}": float(np.mean(full)),
              f"psnr_static_at_{W // 2}x{H // 2}": float(np.mean(half)),
              "command": f"python results/mapping/score_resolution.py {run} {sequence_dir} {out}",
              "load_average_1min": os.getloadavg()[0]}
    Path(out).write_text(json.dumps(record, indent=2) + "\n")
    return record


if __name__ == "__main__":
    if len(sys.argv) != 4:
        sys.exit("usage: python results/mapping/score_resolution.py RUN_DIR SEQUENCE_DIR OUT.json")
    print(json.dumps(main(*sys.argv[1:]), indent=2))
