"""`make ablation`: a named experiment as a resumable Hydra multirun.

    python -m dy3dgs.sweep experiment=quick [repeats=3] [launcher=parallel|local|slurm] [OVERRIDES...]

Runs `bench.py -m +experiment=NAME` with `repeat=0..N-1` (each repeat offsets the seed), the chosen launcher, and
any further Hydra overrides. Each cell skips itself when its record is complete, records a missing real sequence
as skipped (with the reason) and a crash as failed ("X"), so the sweep always runs to its end and running it again
only fills what is missing. Sequences that are absent are listed before the sweep starts.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import yaml

from dy3dgs.errors import ConfigError

REPO = Path(__file__).resolve().parent.parent
CONF = REPO / "conf"
LAUNCHERS = ("basic", "parallel", "local", "slurm")


def parse_args(argv: list[str]) -> tuple[str, int, str, list[str]]:
    """Split `key=value` words into (experiment, repeats, launcher, remaining Hydra overrides)."""
    experiment, repeats, launcher, rest = "quick", 1, "basic", []
    for word in argv:
        key, _, value = word.partition("=")
        if key == "experiment" and value:
            experiment = value
        elif key == "repeats":
            if not value.isdigit() or int(value) < 1:
                raise SystemExit(f"error: repeats={value!r} must be a positive integer")
            repeats = int(value)
        elif key == "launcher":
            if value not in LAUNCHERS:
                raise SystemExit(f"error: launcher={value!r} is not one of {', '.join(LAUNCHERS)}")
            launcher = value
        else:
            rest.append(word)
    if not (CONF / "experiment" / f"{experiment}.yaml").exists():
        known = sorted(p.stem for p in (CONF / "experiment").glob("*.yaml"))
        raise SystemExit(f"error: unknown experiment {experiment!r}; known: {', '.join(known)}")
    return experiment, repeats, launcher, rest


def experiment_params(experiment: str) -> dict[str, list[str]]:
    """The sweep axes that conf/experiment/EXPERIMENT.yaml declares (`hydra.sweeper.params`), each as its values in
    the declared order: the experiment's cells before any command-line override, for the reports that lay them out."""
    path = CONF / "experiment" / f"{experiment}.yaml"
    if not path.is_file():
        known = sorted(p.stem for p in (CONF / "experiment").glob("*.yaml"))
        raise ConfigError(f"unknown experiment {experiment!r} (no {path}); known: {', '.join(known)}")
    declared = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    params = ((declared.get("hydra") or {}).get("sweeper") or {}).get("params") or {}
    return {str(key): [v.strip() for v in str(value).split(",") if v.strip()] for key, value in params.items()}


def command(experiment: str, repeats: int, launcher: str, overrides: list[str]) -> list[str]:
    cmd = [sys.executable, str(REPO / "bench.py"), "-m", f"+experiment={experiment}"]
    if repeats > 1:
        cmd.append(f"repeat=range(0,{repeats})")
    if launcher != "basic":
        cmd.append(f"hydra/launcher={launcher}")
    return cmd + overrides


def report_absent_sequences(experiment: str, overrides: list[str]) -> None:
    """Print which sequences of the experiment are not under the data root (their cells will be `skipped`)."""
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        # the user's overrides too (renderer=torch, data_root=...), less the sweep-only ones Hydra applies itself
        plain = [o for o in overrides if not o.startswith(("hydra.", "hydra/")) and "," not in o]
        cfg = compose("config", overrides=[f"+experiment={experiment}", *plain], return_hydra_config=True)
    names = [s.strip() for s in str(cfg.hydra.sweeper.params.get("seq", "")).split(",") if s.strip()]
    data_root = Path(os.environ.get("DY3DGS_DATA", "data"))
    for word in overrides:
        if word.startswith("data_root="):
            data_root = Path(word.split("=", 1)[1])
    for name in names:
        if name.startswith("synth_"):
            continue
        seq_cfg = yaml.safe_load((CONF / "seq" / f"{name}.yaml").read_text())
        folder = str(seq_cfg.get("path", "")).replace("${data_root}", str(data_root))
        if folder and not Path(folder).is_dir():
            print(f"skipped: {name} (not found at {folder}; `dy3dgs download {name}` fetches it)")


def main(argv: list[str] | None = None) -> int:
    experiment, repeats, launcher, overrides = parse_args(sys.argv[1:] if argv is None else argv)
    report_absent_sequences(experiment, overrides)
    cmd = command(experiment, repeats, launcher, overrides)
    print("running:", " ".join(cmd), flush=True)
    return subprocess.call(cmd, cwd=REPO)


if __name__ == "__main__":
    sys.exit(main())
