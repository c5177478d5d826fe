"""The mapper's regression gates (the `mapping` section of conf/thresholds.yaml): the map must not get worse.

    python -m dy3dgs.eval.map_gates            # measure every mapping gate over its seeds; print figures, verdicts
    python -m dy3dgs.eval.map_gates --write    # ... and write the figures into the gates' `measured_db:` lines

A gate runs the mapper alone (`mapper_alone`): every `keyframe_every`-th frame of the first `frames` frames of a
generated sequence is a keyframe with its ground-truth pose, ground-truth dynamic mask and sensor depth, integrated
in sync mode at the default mapping settings (conf/mapping/default.yaml), so only the mapper is judged, and the same
on every machine. The score is the static-pixel PSNR (dB) of the frames between the keyframes (held-out views),
rendered at their ground-truth poses. Two kinds of gate, each judged on the median over the seeds:

- `psnr_min_db`: the held-out PSNR with `loss` is at least this (the map stays sharp);
- `gain_min_db`: PSNR(loss=paper) - PSNR(loss=uniform) is at least this (the dynamic-aware loss keeps removing the
  moving people: with sensor depth a person the map keeps floats in front of the wall in every later view).

Ground truth drives the mapper's inputs here on purpose: these gates isolate the mapper from the tracker. The full
runs (results/mapping/full_runs*.md) judge the map on the tracker's own poses and masks.
tests/mapping/test_mapping_gates.py runs the same measurements (conf is read there, never copied into the test).
"""

from __future__ import annotations

import argparse
import os
import sys
from dataclasses import dataclass
from datetime import date
from pathlib import Path
from typing import Callable

import numpy as np
import yaml
from omegaconf import OmegaConf

from dy3dgs.eval.gates import CONF, THRESHOLDS, rewrite_measured_lines


def load(path: Path = THRESHOLDS) -> dict:
    """The `mapping` section of conf/thresholds.yaml."""
    return yaml.safe_load(Path(path).read_text())["mapping"]


def mapping_defaults(preset: str = "default", **overrides) -> dict:
    """conf/mapping/<preset>.yaml over default.yaml (a preset's Hydra `defaults` list is default + itself) as Mapper
    keyword arguments (without `enabled`), with `overrides` on top."""
    cfg = OmegaConf.load(CONF / "mapping" / "default.yaml")
    if preset != "default":
        layer = OmegaConf.load(CONF / "mapping" / f"{preset}.yaml")
        layer.pop("defaults", None)
        cfg = OmegaConf.merge(cfg, layer)
    cfg = OmegaConf.to_container(cfg, resolve=True)
    cfg.pop("enabled", None)
    return {**cfg, **overrides}


def pose_lookup(trajectory) -> Callable[[float], np.ndarray]:
    """timestamp (s) -> the 4x4 camera-to-world pose of the trajectory's nearest stamp."""
    def pose_at(t: float) -> np.ndarray:
        return trajectory.poses[int(np.argmin(np.abs(trajectory.timestamps - t)))]
    return pose_at


def mapper_alone(sequence, loss_name: str, renderer_name: str = "cpu", keyframe_every: int = 10,
                 **mapping) -> tuple[dict, dict, list]:
    """Map `sequence` (a TumSequence with ground truth: poses, dynamic masks, sensor depth) from every
    `keyframe_every`-th frame, in sync mode, and score the map on the static pixels of every frame.

    -> (scores, renders, frames): scores has psnr_static_{keyframes,held_out} (dB) and ssim_static_{...} (means
    over the frames of each part), mapping_ms_per_kf, keyframes, gaussians, nan_recoveries, prune_counts;
    renders maps frame number -> HxWx3 uint8 render at the frame's ground-truth pose; frames are the sequence's
    frames in order."""
    from dy3dgs import registry
    from dy3dgs.eval.images import psnr, ssim
    from dy3dgs.mapping.mapper import Keyframe, Mapper

    gt = sequence.ground_truth()
    pose_at = pose_lookup(gt.trajectory)
    mapper = Mapper(sequence.intrinsics, registry.build("renderer", renderer_name), registry.build("loss", loss_name),
                    **mapping_defaults(concurrent=False, **mapping))
    frames = [sequence.frame(i) for i in range(len(sequence))]
    keyframes = set(range(0, len(frames), keyframe_every))
    for i in sorted(keyframes):
        f = frames[i]
        mapper.add_keyframe(Keyframe(i, f.timestamp, f.rgb, f.depth, gt.mask_for(i), pose_at(f.timestamp)))
    summary = mapper.finish()
    rows: dict[str, list] = {"keyframes": [], "held_out": []}
    renders = {}
    for i, f in enumerate(frames):
        static = ~gt.mask_for(i)
        render, _, _ = mapper.render(pose_at(f.timestamp), sequence.intrinsics)
        renders[i] = render
        rows["keyframes" if i in keyframes else "held_out"].append((psnr(render, f.rgb, static),
                                                                     ssim(render, f.rgb, static)))
    scores = {"loss": loss_name, "mapping_ms_per_kf": summary.mapping_ms_per_kf, "keyframes": summary.keyframes,
              "gaussians": summary.gaussians, "nan_recoveries": summary.nan_recoveries,
              "prune_counts": dict(mapper.prune_counts)}
    for part, values in rows.items():
        scores[f"psnr_static_{part}"] = float(np.mean([v[0] for v in values])) if values else None
        scores[f"ssim_static_{part}"] = float(np.mean([v[1] for v in values])) if values else None
    return scores, renders, frames


@dataclass(frozen=True)
class Verdict:
    """One gate over its seeds: `values` per seed (dB), their median, the floor it must reach."""

    name: str
    values: tuple[float, ...]
    floor: float

    @property
    def median(self) -> float:
        return float(np.median(self.values))

    @property
    def holds(self) -> bool:
        return bool(np.isfinite(self.median) and self.median >= self.floor)

    def line(self) -> str:
        figures = ", ".join(f"{v:.2f}" for v in self.values)
        return (f"{'ok  ' if self.holds else 'FAIL'} {self.name}: median {self.median:.2f} dB (seeds: {figures}) "
                f"vs floor {self.floor:g} dB")


def gate_key(gate: dict) -> str:
    return f"{gate['seq']}-{gate['name']}"


class MapGateRunner:
    """Runs (and remembers) the mapper alone on one generated sequence, seed and loss: a gain gate reuses the
    paper runs of a PSNR gate on the same sequence. `cache`: where generated sequences live."""

    def __init__(self, section: dict, cache: Path | None = None, **mapping) -> None:
        self.frames = int(section["frames"])
        self.keyframe_every = int(section["keyframe_every"])
        self.size = list(section.get("resolution", [320, 240]))
        self.cache = Path(cache or os.environ.get("DY3DGS_CACHE", "~/.cache/dy3dgs")).expanduser()
        self.mapping = mapping  # overrides of the default mapping settings (to show that a gate can fail)
        self._psnr: dict[tuple, float] = {}

    def heldout_psnr(self, seq: str, loss: str, seed: int) -> float:
        """Static-pixel PSNR (dB) of the held-out frames of generator seed `seed` of `seq` (synth_<preset>)."""
        from dy3dgs.data.synthetic import write_sequence
        from dy3dgs.data.tum import TumSequence

        key = (seq, loss, int(seed))
        if key not in self._psnr:
            preset = seq.removeprefix("synth_")
            folder = write_sequence(self.cache, preset, "tum", frames=self.frames, seed=int(seed))
            scores, _, _ = mapper_alone(TumSequence(str(folder), resize=self.size), loss,
                                        keyframe_every=self.keyframe_every, **self.mapping)
            self._psnr[key] = float(scores["psnr_static_held_out"])
        return self._psnr[key]

    def verdict(self, gate: dict, seeds: list[int]) -> Verdict:
        if "psnr_min_db" in gate:
            values = tuple(self.heldout_psnr(gate["seq"], gate.get("loss", "paper"), s) for s in seeds)
            return Verdict(gate_key(gate), values, float(gate["psnr_min_db"]))
        values = tuple(self.heldout_psnr(gate["seq"], "paper", s) - self.heldout_psnr(gate["seq"], "uniform", s)
                       for s in seeds)
        return Verdict(gate_key(gate), values, float(gate["gain_min_db"]))


def measure(runner: MapGateRunner, section: dict) -> list[Verdict]:
    """Every gate of the `mapping` section, in the file's order."""
    return [runner.verdict(g, list(section["seeds"])) for g in section["gates"]]


def write_measured(verdicts: list[Verdict], path: Path = THRESHOLDS, note: str | None = None) -> None:
    """Replace the `measured_db:` line of each mapping gate (in the file's order) with the new figures; the rest
    of the file, comments included, is kept."""
    rewrite_measured_lines(path, "measured_db", verdicts, 2, note or f"{date.today().isoformat()}, python -m "
                           "dy3dgs.eval.map_gates")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m dy3dgs.eval.map_gates", description=__doc__.split("\n")[0])
    parser.add_argument("--write", action="store_true", help="write the figures into conf/thresholds.yaml")
    parser.add_argument("--note", help="the `note:` text beside the figures (default: today's date)")
    args = parser.parse_args(argv)
    section = load()
    verdicts = measure(MapGateRunner(section), section)
    for verdict in verdicts:
        print(verdict.line())
    if args.write:
        write_measured(verdicts, note=args.note)
        print(f"figures written to {THRESHOLDS}; set the floors beside them")
    return 0 if all(v.holds for v in verdicts) else 1


if __name__ == "__main__":
    sys.exit(main())
