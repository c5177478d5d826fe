"""Would a higher transmittance floor end the blending loops sooner? Measured on a real map.

Run:  python results/mapping/transmittance_floor.py RUN_DIR [--views 4] [--out results/mapping/transmittance_floor.json]
RUN_DIR is a bench.py run folder with a map (`map.ply`, `trajectory.txt`, `config.yaml`); `rasterizer_work.py`'s
docstring has the run. The map is rendered by the compiled forward pass at the mapping resolution from evenly spaced
frames of its trajectory, once per floor T_min (a pixel stops before the Gaussian that would take its transmittance
below T_min, gsplat's rule; the default is base.TRANSMITTANCE_MIN = 1e-4). Per view and floor:

- the share of the tile lists' entries that pixels blend down to (their last blended entry);
- the same for the longest-blending pixel of each 16-pixel tile row: a row's loop can end only after it;
- the largest and the RMS change of the rendered colour against the default floor.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf

from dy3dgs import registry
from dy3dgs.eval.trajectory_io import read_tum_trajectory
from dy3dgs.mapping.mapper import _camera
from dy3dgs.mapping.ply import renderable_from_ply
from dy3dgs.mapping.render.base import ALPHA_MAX, ALPHA_MIN, TRANSMITTANCE_MIN
from dy3dgs.mapping.render.cpu_renderer import load_kernel
from dy3dgs.report.records import provenance, write_json_atomic

TILE = 16
FLOORS = (TRANSMITTANCE_MIN, 1e-3, 3e-3, 1e-2, 3e-2)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--views", type=int, default=4)
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "transmittance_floor.json")
    args = parser.parse_args()
    ops = load_kernel()
    if ops is None:
        raise SystemExit("the compiled rasterizer could not be built here; this diagnostic reads its outputs")
    cfg = OmegaConf.load(args.run_dir / "config.yaml")
    sequence = registry.build("dataset", cfg.seq)
    resolution = cfg.mapping.get("resolution")
    intrinsics = sequence.intrinsics.resized(*resolution) if resolution is not None else sequence.intrinsics
    W, H = intrinsics.width, intrinsics.height
    g = renderable_from_ply(args.run_dir / "map.ply")
    trajectory = read_tum_trajectory(args.run_dir / "trajectory.txt")
    renderer = registry.build("renderer", "cpu")
    views = []
    for index in np.linspace(0, len(trajectory) - 1, args.views).round().astype(int):
        viewmat, K = _camera(trajectory.poses[index], intrinsics)
        with torch.no_grad():
            _, _, meta = renderer.rasterize(g["means"], g["quats"], g["scales"], g["opacities"], g["colors"],
                                            viewmat, K, W, H, render_mode="RGB+D")
            means2d = meta["means2d"].reshape(-1, 2).contiguous()
            conics = meta["conics"].reshape(-1, 3).contiguous()
            features = torch.cat([g["colors"], meta["depths"].reshape(-1, 1)], 1).contiguous()
            ids, offsets = meta["gaussian_ids"], meta["tile_offsets"]
            offsets_np = offsets.numpy()
            tile_of_pixel = (np.arange(H)[:, None] // TILE) * meta["tiles_x"] + np.arange(W)[None, :] // TILE
            list_length = np.diff(offsets_np)[tile_of_pixel]
            reference, floors = None, {}
            for floor in FLOORS:
                out, _, _, last = ops.rasterize_forward(means2d, conics, g["opacities"].contiguous(), features, None,
                                                        ids, offsets, 1, H, W, TILE, ALPHA_MAX, ALPHA_MIN, floor, 1)
                colour = out.reshape(H, W, -1)[..., :3].numpy()
                reference = colour if reference is None else reference
                blended = last.reshape(H, W).numpy() - offsets_np[tile_of_pixel]
                row_longest = blended.reshape(H, W // TILE, TILE).max(axis=2)
                difference = colour - reference
                floors[f"{floor:g}"] = {
                    "pixels_blend_share_of_their_list": float(blended.sum() / max(list_length.sum(), 1)),
                    "tile_rows_longest_pixel_share": float(row_longest.sum() / max(list_length[:, ::TILE].sum(), 1)),
                    "colour_change_max": float(np.abs(difference).max()),
                    "colour_change_rms": float(np.sqrt((difference ** 2).mean()))}
        views.append({"frame": int(index), "floors": floors})
        print(json.dumps(views[-1]))
    record = {"run_dir": str(args.run_dir), "gaussians": int(len(g["means"])), "resolution": [W, H], "views": views,
              "command": f"python results/mapping/transmittance_floor.py {args.run_dir} --views {args.views}",
              **provenance()}
    write_json_atomic(args.out, record)


if __name__ == "__main__":
    main()
