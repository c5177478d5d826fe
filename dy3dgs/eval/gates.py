"""The synthetic regression gates of conf/thresholds.yaml: run them over generator seeds, judge them, re-measure.

    python -m dy3dgs.eval.gates            # measure every synthetic gate over its seeds; print figures and verdicts
    python -m dy3dgs.eval.gates --write    # ... and write the figures into the gates' `measured:` lines

A gate runs one variant end to end (bench's own pipeline, mapping off) on the first `frames` frames of a
generated sequence, once per generator seed (`seq.seed`), and holds when the *median* over the seeds is under its
ceiling: one seed's monocular chaos does not flake it, a regression on most seeds fails it. A ratio gate holds
when the median over the seeds of ATE(variant) / ATE(same variant, mask=none) is under `ratio_max`. A gate may
set its own `frames` (the balloon must have crossed the view), `slow: true` (run by `make test-slow` only) and
`known_failure: REASON` (a strict xfail in the tests, until it holds again).

tests/test_regression_gates.py runs the same measurements (conf is read there, never copied into the test).
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
from dataclasses import dataclass
from datetime import date
from pathlib import Path
from typing import Callable

import numpy as np
import yaml

CONF = Path(__file__).resolve().parents[2] / "conf"
THRESHOLDS = CONF / "thresholds.yaml"


@dataclass(frozen=True)
class Verdict:
    """One gate over its seeds: `values` per seed (ATE in m, or the ratio), their median, the ceiling."""

    name: str
    values: tuple[float, ...]
    ceiling: float

    @property
    def median(self) -> float:
        return float(np.median(self.values))

    @property
    def holds(self) -> bool:
        return bool(np.isfinite(self.median) and self.median <= self.ceiling)

    def line(self) -> str:
        figures = ", ".join(f"{v:.4f}" for v in self.values)
        return (f"{'ok  ' if self.holds else 'FAIL'} {self.name}: median {self.median:.4f} (seeds: {figures}) "
                f"vs ceiling {self.ceiling:g}")


def load(path: Path = THRESHOLDS) -> dict:
    """The `synthetic` section of conf/thresholds.yaml."""
    return yaml.safe_load(Path(path).read_text())["synthetic"]


def gate_key(gate: dict) -> str:
    return f"{gate['seq']}-{gate['name']}"


class GateRunner:
    """Runs (and remembers) one variant on one generated sequence and seed; a ratio gate reuses the runs of the
    ATE gates with the same variant. `compose(overrides)` builds the run config (the test's or Hydra's own)."""

    def __init__(self, compose: Callable[[list[str]], object], out_dir: Path, frames: int) -> None:
        self.compose, self.out_dir, self.frames = compose, Path(out_dir), int(frames)
        self._ate: dict[tuple, float] = {}

    def ate(self, seq: str, variant: dict, seed: int, frames: int | None = None) -> float:
        """ATE RMSE (m) of `variant` on the first `frames` (default: the section's) frames of generator seed
        `seed` of `seq`; inf when the run gives none."""
        from dy3dgs.pipeline import run

        frames = int(frames or self.frames)
        key = (seq, tuple(sorted(variant.items())), int(seed), frames)
        if key not in self._ate:
            overrides = [f"seq={seq}", f"seq.seed={seed}", f"seq.frames={frames}", "mapping.enabled=false",
                         "save_figures=false", f"records_dir={self.out_dir / 'records'}",
                         *(f"{axis}={name}" for axis, name in variant.items())]
            name = "_".join([seq, *variant.values(), f"s{seed}", f"f{frames}"])
            metrics = run(self.compose(overrides), self.out_dir / name, progress=False)
            value = metrics.get("ate_rmse_m") if metrics.get("status") == "ok" else None
            self._ate[key] = float(value) if value is not None else float("inf")
        return self._ate[key]

    def ate_gate(self, gate: dict, seeds: list[int]) -> Verdict:
        values = tuple(self.ate(gate["seq"], gate["variant"], s, gate.get("frames")) for s in seeds)
        return Verdict(gate_key(gate), values, float(gate["ate_rmse_max_m"]))

    def ratio_gate(self, gate: dict, seeds: list[int], variant: dict | None = None) -> Verdict:
        """ATE(variant) / ATE(variant with mask=none) per seed; `variant` replaces the gate's (to test the gate)."""
        variant = dict(variant or gate["variant"])
        frames = gate.get("frames")
        values = tuple(self.ate(gate["seq"], variant, s, frames) / self.ate(gate["seq"], {**variant, "mask": "none"},
                                                                             s, frames)
                       for s in seeds)
        return Verdict(gate_key(gate), values, float(gate["ratio_max"]))


def measure(runner: GateRunner, synthetic: dict) -> list[Verdict]:
    """Every gate of the `synthetic` section, ATE gates first, in the file's order."""
    seeds = list(synthetic["seeds"])
    return ([runner.ate_gate(g, seeds) for g in synthetic["gates"]]
            + [runner.ratio_gate(g, seeds) for g in synthetic["ratios"]])


def write_measured(verdicts: list[Verdict], path: Path = THRESHOLDS, note: str | None = None) -> None:
    """Replace the `measured:` line of each gate (in the file's order: gates, then ratios) with the new figures;
    the rest of the file, comments included, is kept."""
    rewrite_measured_lines(path, "measured", verdicts, 4, note or f"{date.today().isoformat()}, python -m "
                           "dy3dgs.eval.gates")


def rewrite_measured_lines(path: Path, key: str, verdicts, digits: int, note: str) -> None:
    """Replace the `<key>:` lines of `path`, one per verdict in the file's order, with `{seeds: [...], median: ...,
    note: '...'}` at `digits` decimals (verdicts: anything with `values` and `median`); the rest of the file,
    comments included, is kept. The synthetic gates (`measured`) and the mapping gates (map_gates, `measured_db`)
    both record their figures through this."""
    lines = Path(path).read_text().splitlines(keepends=True)
    slots = [i for i, line in enumerate(lines) if re.match(rf"^\s+{key}:", line)]
    if len(slots) != len(verdicts):
        raise SystemExit(f"{path}: {len(slots)} `{key}:` lines for {len(verdicts)} gates; give each gate one")
    note = note.replace("'", "''")  # a quote inside YAML's single-quoted scalar is written twice
    for i, verdict in zip(slots, verdicts):
        indent = lines[i][: len(lines[i]) - len(lines[i].lstrip())]
        figures = ", ".join(f"{v:.{digits}f}" for v in verdict.values)
        lines[i] = f"{indent}{key}: {{seeds: [{figures}], median: {verdict.median:.{digits}f}, note: '{note}'}}\n"
    Path(path).write_text("".join(lines))


def _compose(overrides: list[str]):
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose("config", overrides=overrides)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m dy3dgs.eval.gates", description=__doc__.split("\n")[0])
    parser.add_argument("--write", action="store_true", help="write the figures into conf/thresholds.yaml")
    parser.add_argument("--note", help="the `note:` text beside the figures (default: today's date)")
    args = parser.parse_args(argv)
    synthetic = load()
    with tempfile.TemporaryDirectory() as tmp:
        verdicts = measure(GateRunner(_compose, Path(tmp), synthetic["frames"]), synthetic)
    known = {gate_key(g) for g in [*synthetic["gates"], *synthetic["ratios"]] if g.get("known_failure")}
    for verdict in verdicts:
        print(verdict.line() + (" (known failure: see its `known_failure`)" if verdict.name in known else ""))
    if args.write:
        write_measured(verdicts, note=args.note)
        print(f"figures written to {THRESHOLDS}; set the ceilings beside them")
    return 0 if all(v.holds or v.name in known for v in verdicts) else 1


if __name__ == "__main__":
    sys.exit(main())
