"""Ghosting of moving objects in the static map: loss=paper vs loss=uniform on a synthetic dynamic sequence.

Measures the mapper alone: keyframes (every `--keyframe-every`-th frame) come with the ground-truth poses, the
ground-truth dynamic masks (standing in for the fused mask) and the sensor depth of the synthetic sequence, so
the two runs differ only in the loss. Scores PSNR / SSIM on the static pixels (ground-truth mask) of every frame
(keyframes and the held-out frames between them) and writes results/mapping/ghosting.png + ghosting.json.

Run from the repository root:  python results/mapping/make_ghosting.py  [--preset walking --frames 120]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import yaml

from dy3dgs.data.synthetic import write_sequence
from dy3dgs.data.tum import TumSequence
from dy3dgs.eval.images import psnr
from dy3dgs.eval.map_gates import mapper_alone, mapping_defaults

REPO = Path(__file__).resolve().parents[2]


def figure(path: Path, frame, mask, renders: dict, results: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    static = ~mask
    fig, axes = plt.subplots(2, 3, figsize=(12, 6.4))
    shaded = frame.rgb.copy()
    shaded[mask] //= 3
    panels = [(frame.rgb, "target frame"), (renders["paper"], "static render, loss=paper"),
              (renders["uniform"], "static render, loss=uniform"), (shaded, "static pixels scored (dynamic dimmed)")]
    for ax, (image, title) in zip(axes.flat[:3], panels[:3]):
        ax.imshow(image)
        ax.set_title(title)
    axes.flat[3].imshow(panels[3][0])
    axes.flat[3].set_title(panels[3][1])
    for ax, name in zip(axes.flat[4:], ("paper", "uniform")):
        err = np.abs(renders[name].astype(np.float32) - frame.rgb).mean(axis=-1)
        err[~static] = 0
        ax.imshow(err, cmap="magma", vmin=0, vmax=80)
        score = psnr(renders[name], frame.rgb, static)
        ax.set_title(f"|error| on static pixels, loss={name}\nthis frame: {score:.2f} dB")
    for ax in axes.flat:
        ax.axis("off")
    p, u = results["paper"], results["uniform"]
    held_p, held_u = p["psnr_static_held_out"], u["psnr_static_held_out"]
    fig.suptitle(f"PSNR on static pixels (all held-out frames): paper {held_p:.2f} dB vs uniform {held_u:.2f} dB "
                 f"(+{held_p - held_u:.2f} dB); keyframes: {p['psnr_static_keyframes']:.2f} vs "
                 f"{u['psnr_static_keyframes']:.2f} dB", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--preset", default="walking")
    parser.add_argument("--frames", type=int, default=120)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--keyframe-every", type=int, default=10)
    parser.add_argument("--renderer", default="cpu")
    parser.add_argument("--size", type=int, nargs=2, default=[320, 240], help="evaluation resolution W H")
    parser.add_argument("--cache", default="~/.cache/dy3dgs")
    parser.add_argument("--out", default=str(REPO / "results" / "mapping"))
    parser.add_argument("--name", default="ghosting", help="output basename: <out>/<name>.png and .json")
    parser.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                        help="mapping overrides, e.g. iterations=30 (YAML values)")
    args = parser.parse_args()
    overrides = {k: yaml.safe_load(v) for k, v in (item.split("=", 1) for item in args.set)}
    folder = write_sequence(Path(args.cache).expanduser(), args.preset, "tum", frames=args.frames, seed=args.seed)
    sequence = TumSequence(str(folder), resize=list(args.size))
    results, renders = {}, {}
    for loss in ("paper", "uniform"):
        start = time.perf_counter()
        results[loss], all_renders, frames = mapper_alone(sequence, loss, args.renderer, args.keyframe_every,
                                                           **overrides)
        results[loss]["wall_s"] = time.perf_counter() - start
        renders[loss] = all_renders
        print(json.dumps(results[loss]), flush=True)
    gt = sequence.ground_truth()
    # show the held-out frame where the two maps differ most on static pixels
    held = [i for i in range(len(frames)) if i % args.keyframe_every]
    gap = [psnr(renders["paper"][i], frames[i].rgb, ~gt.mask_for(i)) - psnr(renders["uniform"][i], frames[i].rgb,
                                                                            ~gt.mask_for(i)) for i in held]
    shown = held[int(np.argmax(gap))]
    out = Path(args.out)
    figure(out / f"{args.name}.png", frames[shown], gt.mask_for(shown), {k: v[shown] for k, v in renders.items()},
           results)
    record = {"sequence": f"synthetic {args.preset}, {args.frames} frames, seed {args.seed}, tum layout, "
                          f"evaluated at {args.size[0]}x{args.size[1]}",
              "inputs": "ground-truth poses, ground-truth dynamic masks, sensor depth (mapper measured alone)",
              "keyframe_every": args.keyframe_every, "renderer": args.renderer, "figure_frame": shown,
              "mapping": mapping_defaults(**overrides), "results": results,
              "psnr_gain_db_held_out": results["paper"]["psnr_static_held_out"]
              - results["uniform"]["psnr_static_held_out"],
              "psnr_gain_db_keyframes": results["paper"]["psnr_static_keyframes"]
              - results["uniform"]["psnr_static_keyframes"]}
    (out / f"{args.name}.json").write_text(json.dumps(record, indent=2) + "\n")
    print(f"wrote {out / args.name}.png: held-out gain {record['psnr_gain_db_held_out']:.2f} dB")


if __name__ == "__main__":
    main()
