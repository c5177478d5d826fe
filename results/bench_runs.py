"""One `bench.py` run in a subprocess and its metrics, for the study scripts beside this file.

    from bench_runs import bench_metrics, sim3_ate_cm   # results/*.py run as scripts: this folder is on sys.path
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def bench_metrics(overrides: list[str], out: Path) -> dict:
    """Run `bench.py` with the Hydra `overrides`, its run folder `out` and its records in `out.parent/records`
    (output silenced) -> the run's metrics.json as a dict, or {} when it wrote none (a run that crashed)."""
    command = [sys.executable, "bench.py", *overrides, f"hydra.run.dir={out}", f"records_dir={out.parent / 'records'}"]
    subprocess.run(command, cwd=ROOT, check=False, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    path = out / "metrics.json"
    return json.loads(path.read_text()) if path.exists() else {}


def sim3_ate_cm(metrics: dict) -> float | None:
    """The Sim(3) ATE of a run's metrics in cm (its plain ATE where no Sim(3) figure is recorded), or None."""
    ate = metrics.get("ate_rmse_sim3_m") or metrics.get("ate_rmse_m")
    return None if ate is None else 100.0 * ate
