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

from dy3dgs.mapping.render.base import TRANSMITTANCE_MIN
from dy3dgs.report.records import provenance, write_json_atomic
from rasterizer_work import TILE, binned_views, compiled_kernel  # this folder: run as a script

FLOORS = (TRANSMITTANCE_MIN, 1e-3, 3e-3, 1e-2, 3e-2)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--views", type=int, default=4)
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "transmittance_floor.json")
    args = parser.parse_args()
    ops = compiled_kernel()
    gaussians, resolution, binned = binned_views(args.run_dir, args.views)
    views = []
    for v in binned:
        offsets_np, tile = v.offsets.numpy(), v.tile_of_pixel()
        list_length = np.diff(offsets_np)[tile]
        reference, floors = None, {}
        for floor in FLOORS:
            with torch.no_grad():
                out, _, _, last = v.forward(ops, floor)
            colour = out.reshape(v.height, v.width, -1)[..., :3].numpy()
            reference = colour if reference is None else reference
            blended = last.reshape(v.height, v.width).numpy() - offsets_np[tile]
            row_longest = blended.reshape(v.height, v.width // TILE, TILE).max(axis=2)
            difference = colour - reference
            floors[f"{floor:g}"] = {
                "pixels_blend_share_of_their_list": float(blended.sum() / max(list_length.sum(), 1)),
                "tile_rows_longest_pixel_share": float(row_longest.sum() / max(list_length[:, ::TILE].sum(), 1)),
                "colour_change_max": float(np.abs(difference).max()),
                "colour_change_rms": float(np.sqrt((difference ** 2).mean()))}
        views.append({"frame": v.frame, "floors": floors})
        print(json.dumps(views[-1]))
    record = {"run_dir": str(args.run_dir), "gaussians": gaussians, "resolution": resolution, "views": views,
              "command": f"python results/mapping/transmittance_floor.py {args.run_dir} --views {args.views}",
              **provenance()}
    write_json_atomic(args.out, record)


if __name__ == "__main__":
    main()
