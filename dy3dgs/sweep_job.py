"""One job of a run or a sweep: skip it when already done, record failures instead of dying in a sweep.

A sweep (Hydra multirun) calls this once per cell. A cell whose complete record exists for the same run
identity is not run again (so an interrupted sweep, started again, only runs what is missing); a cell on a real
sequence that is not under the data root is recorded as `skipped` with the reason; a cell that fails is recorded
as `failed` with its error (an "X" in the tables) and the sweep goes on.
"""

from __future__ import annotations

import logging
import traceback
from pathlib import Path
from typing import Any

from omegaconf import DictConfig

from dy3dgs.errors import DatasetError, Dy3dgsError

log = logging.getLogger(__name__)


def config_data_kind(cfg: DictConfig) -> str:
    """The data kind of a run whose sequence could not be opened: generated ('synthetic') for the synthetic
    dataset, else what the folder's marker says ('unknown' when there is no folder)."""
    from dy3dgs.data.marker import data_kind_of

    if str(cfg.seq.name) == "synthetic":
        return "synthetic"
    path = cfg.seq.get("path") if "path" in cfg.seq else None
    return data_kind_of(str(path)) if path and Path(str(path)).is_dir() else "unknown"


def _failure_record(cfg: DictConfig, run_id: str, status: str, error: str) -> dict[str, Any]:
    from omegaconf import OmegaConf

    from dy3dgs.pipeline import sequence_label, variant_label, variant_of
    from dy3dgs.report import records
    from dy3dgs.run_config import run_seed

    variant = variant_of(cfg)
    return {
        "run_id": run_id,
        "config_hash": run_id,
        "status": status,
        "error": error,
        "sequence": sequence_label(cfg),
        "variant": variant,
        "variant_label": variant_label(variant),
        **{f"variant_{axis}": name for axis, name in variant.items()},
        "seed": int(cfg.seed),
        "sequence_seed": cfg.seq.get("seed"),
        "repeat": int(cfg.repeat),
        "run_seed": run_seed(cfg),
        "data_kind": config_data_kind(cfg),
        "cell_hash": records.cell_identity(OmegaConf.to_container(cfg, resolve=True)),
        "provenance": records.provenance(),
    }


def run_job(cfg: DictConfig, out_dir: Path, in_sweep: bool) -> dict[str, Any] | None:
    """Run `cfg` into `out_dir` unless its record is complete; returns the metrics (None when skipped)."""
    from dy3dgs.pipeline import run, run_identity
    from dy3dgs.report import records
    from dy3dgs.run_config import check_config

    check_config(cfg)  # a typo'd `+key=` fails the whole sweep, never one recorded cell after another
    records_dir = Path(str(cfg.records_dir))
    run_id = run_identity(cfg)
    if in_sweep and records.is_complete(records_dir, run_id):
        log.info("cell %s already complete: not run again", run_id)
        return None
    try:
        return run(cfg, out_dir, progress=not in_sweep)
    except DatasetError as exc:
        if not in_sweep:
            raise
        records.append_record(records_dir, _failure_record(cfg, run_id, "skipped", str(exc)))
        print(f"skipped: {exc}", flush=True)
        return None
    except Dy3dgsError:
        if not in_sweep:
            raise
        records.append_record(records_dir, _failure_record(cfg, run_id, "failed", traceback.format_exc(limit=1)))
        return None
    except Exception as exc:  # noqa: BLE001 - a crashed cell is a tracking failure, recorded, not a dead sweep
        records.append_record(records_dir, _failure_record(cfg, run_id, "failed", f"{type(exc).__name__}: {exc}"))
        if not in_sweep:
            raise
        log.error("cell %s failed: %s\n%s", run_id, exc, traceback.format_exc())
        return None
