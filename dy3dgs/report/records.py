"""Run records: atomic file writes, one JSON record per run, their collation into one table, provenance.

Layout of a records folder (the "results table" that `make tables` reads):

    records_dir/runs/<run_id>.json   one complete record per run, written atomically (temp file + os.replace)
    records_dir/runs.csv             a CSV view of all records, regenerated atomically by `write_runs_csv`

`run_id` = the config hash (its config includes `repeat`; `make_run_id` adds it for hashes without), so re-running a sweep cell replaces its record instead of adding
a duplicate row, and concurrent writers can never leave half a row: a reader sees either the old complete file or
the new complete file. A record whose `status` is "ok" or "failed" marks its sweep cell done (`is_complete`);
a failed run is a result (a tracking failure, "X" in the tables), not a reason to run the cell again.

A record row is a flat-ish dict; nested dicts (`variant`, `provenance`) are flattened by `read_records` into
columns `variant.mask`, `provenance.git_commit`, ... . The fields the table tools read are listed in
`RECORD_FIELDS`.

The records behind the committed tables are committed too, one JSON Lines file per experiment
(`results/records/<experiment>.jsonl`, written by `python -m dy3dgs.report.records export RECORDS_DIR
--experiment NAME`); `read_records` reads either form. `cell_identity` says which table cell a run is in.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import platform
import socket
import subprocess
import sys
import tempfile
import warnings
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np

from dy3dgs.errors import Dy3dgsError

# What each field of a run record means; the pipeline writes them, tables.py reads them.
RECORD_FIELDS = {
    "run_id": "id of the run: its config hash (which includes `repeat`), or make_run_id(hash, repeat)",
    "config_hash": "config_hash() of the composed config, without volatile keys",
    "cell_hash": "cell_identity() of the resolved config: '<row>-<sequence>', without repeat and seeds; runs with "
                 "one cell_hash are one table cell",
    "repeat": "repeat index within the sweep cell (int)",
    "sequence_seed": "the generator seed of a synthetic sequence (seq.seed), None for recorded datasets",
    "data_kind": "'real' (a recording) | 'synthetic' (our generator's frames, from its marker file); absent in "
                 "old records: synth_* sequences count as synthetic, others as unknown (in no real table)",
    "status": "'ok' | 'failed' (tracking failure; 'X' in tables) | 'skipped', 'partial', ... = not complete",
    "error": "one-line error message of a failed run, else absent/None",
    "sequence": "sequence name as in conf/seq (tum_fr3_walking_xyz, bonn_balloon2, synth_walking, ...)",
    "row_label": "optional row label in the tables; default built from the variant",
    "variant": "dict mask, pose, flow, depth, loss, renderer, method -> chosen names (or flat variant_mask, ...); "
               "variant.method: 'dy3dgs' (ours; the default, absent in old records) | 'dso' (the peer)",
    "frames": "frames processed", "lost_frames": "frames whose tracking was lost",
    "frames_tracked": "frames with a pose (written by peers; ours: frames - lost_frames)",
    "frames_in_sequence": "frames the sequence has",
    "timing_group": "id shared by runs timed side by side in one script (speed ratios compare only within one)",
    "ate_rmse_m": "ATE RMSE, all frames (m)", "ate_rmse_kf_m": "ATE RMSE, keyframes only (m)",
    "ate_rmse_sim3_m": "ATE RMSE, all frames, after Sim(3) alignment whatever the depth (m; = ate_rmse_m monocular)",
    "ate_alignment": "'sim3' | 'se3' | 'none'",
    "rpe_trans_m": "RPE translation RMSE (m, delta 1 frame)", "rpe_rot_deg": "RPE rotation RMSE (deg)",
    "tracking_fps": "frames / tracking time", "fps_end_to_end": "frames / wall time of the whole run",
    "mapping_ms_per_kf": "mapping time per keyframe (ms)", "network_update_ms": "pose/mask update time per frame (ms)",
    "mem_peak_mb": "peak RSS (MB)", "cuda_mem_peak_mb": "peak CUDA memory allocated (MB) or None",
    "mask_iou": "dynamic-mask IoU vs ground truth (micro-average) or None",
    "mask_precision": "dynamic-mask precision or None", "mask_recall": "dynamic-mask recall or None",
    "provenance": "provenance(): git_commit, dirty, device, date, host, python, torch",
}

# Keys that say where outputs go, not what is computed: left out of the hash, at any depth, so that the same
# config has the same hash on every machine and in every output folder. `seed` and `repeat` stay in: two
# repeats of one sweep cell are two runs with two records.
VOLATILE_KEYS = frozenset(
    {"hydra", "records_dir", "output_dir", "run_dir", "cache_dir", "data_root", "save_figures"}
)

COMPLETE_STATUSES = ("ok", "failed")


class RecordError(Dy3dgsError):
    """A records folder or record file is unusable."""


def _json_safe(value: Any) -> Any:
    """Plain-JSON version of `value`: numpy scalars/arrays to Python, NaN/inf to None (strict JSON has no NaN)."""
    if isinstance(value, Mapping):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return _json_safe(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Path):
        return str(value)
    return value


def write_text_atomic(path: str | Path, text: str, encoding: str = "utf-8") -> Path:
    """Write `text` to `path` so that readers only ever see the old or the new complete file.

    The text goes to a temp file in the same folder (same filesystem, so os.replace is atomic), is flushed and
    fsynced, then renamed over `path`. On any exception the temp file is removed and `path` is untouched.
    """
    return write_bytes_atomic(path, text.encode(encoding))


def _umask() -> int:
    """The process's file-creation mask, read without changing it where Linux says it (/proc), else by the
    set-and-restore round trip."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def write_bytes_atomic(path: str | Path, data: bytes) -> Path:
    """Write `data` (e.g. an encoded PNG) to `path` atomically; see write_text_atomic. The file gets the mode a
    plain open() would give it (0666 less the umask), not mkstemp's private 0600."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def write_json_atomic(path: str | Path, data: Any) -> Path:
    """Write `data` as indented, strict JSON (NaN -> null, numpy -> Python) atomically; see write_text_atomic."""
    text = json.dumps(_json_safe(data), indent=2, sort_keys=True, allow_nan=False) + "\n"
    return write_text_atomic(path, text)


def _strip_volatile(value: Any, exclude: frozenset[str]) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _strip_volatile(v, exclude) for k, v in value.items() if str(k) not in exclude}
    if isinstance(value, (list, tuple)):
        return [_strip_volatile(v, exclude) for v in value]
    return value


def config_hash(cfg: Mapping[str, Any], exclude: Iterable[str] = VOLATILE_KEYS, length: int = 12) -> str:
    """Stable hex hash of a config dict: sorted-key JSON without the `exclude` keys (at any depth).

    Pass a plain dict (`OmegaConf.to_container(cfg, resolve=True)`); equal configs give equal hashes regardless
    of key order, process or machine.
    """
    clean = _json_safe(_strip_volatile(cfg, frozenset(exclude)))
    text = json.dumps(clean, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha1(text.encode("utf-8")).hexdigest()[:length]


# Keys of the top level that say which run of a cell this is, not what the cell computes.
RUN_KEYS = ("repeat", "seed")
# Keys of the `seq` group that pick the sequence (a table's column), as opposed to how it is read (frames,
# stride, resize, ...: part of the row). `seed` is the generator seed: runs over several seeds are one cell.
SEQUENCE_PICK_KEYS = ("name", "preset", "label", "path")
# Settings of a run that change only where outputs go or what is drawn (the pipeline's run identity leaves them out
# as well, dy3dgs.pipeline.NON_IDENTITY_KEYS), which script timed it (`timing_group`), and where a peer's program
# lies on this machine (`method.binary`): none of them changes what a cell computes.
OUTPUT_ONLY_KEYS = VOLATILE_KEYS | {"bad_frames", "timing_group", "binary"}
# A peer (method.name other than dy3dgs) is configured by its `method` group only: our pipeline's groups and the
# method's where-and-how-long settings do not change what it computes (as dy3dgs.peers.peer_identity).
PEER_IGNORED_GROUPS = ("flow", "depth", "mask", "pose", "tracking", "loss", "renderer", "mapping")
PEER_IGNORED_METHOD_KEYS = ("timeout_s", "keep_scratch", "scratch_dir")
# Ours with `mapping.enabled: false` builds no map: the map's settings and the groups only the map uses (its
# rendering loss and rasterizer) do not change what such a cell computes, so a new mapping option leaves the
# tracking-only tables (the peers among them) on their configuration.
MAP_ONLY_GROUPS = ("loss", "renderer")


def cell_identity(resolved_cfg: Mapping[str, Any]) -> str:
    """The table cell a run belongs to: '<row hash 12 hex>-<sequence hash 8 hex>'.

    `resolved_cfg` is the run's whole config as a plain dict (`OmegaConf.to_container(cfg, resolve=True)`). The
    hash leaves out `repeat` and `seed` (top level), the generator seed `seq.seed` and output-only keys at any
    depth, so repeats and generator seeds of one configuration share a cell, and anything else that differs
    (frame count, a typo'd `+maks=fused` key, a threshold) makes another. A peer's cell leaves out our pipeline's
    groups and its method's timeout/scratch settings (PEER_IGNORED_GROUPS, PEER_IGNORED_METHOD_KEYS); a run of ours
    without a map leaves out the map's settings (MAP_ONLY_GROUPS). The row part also leaves out the keys
    that pick the sequence (`seq.name/preset/label/path`; a path by its folder name only, so machines agree):
    equal row parts on two sequences are one row of a table.
    """
    clean = _strip_volatile(resolved_cfg, OUTPUT_ONLY_KEYS)
    for key in RUN_KEYS:
        clean.pop(key, None)
    method = clean.get("method")
    if isinstance(method, Mapping) and method.get("name", "dy3dgs") != "dy3dgs":
        for key in PEER_IGNORED_GROUPS:
            clean.pop(key, None)
        clean["method"] = {k: v for k, v in method.items() if k not in PEER_IGNORED_METHOD_KEYS}
    mapping = clean.get("mapping")
    if isinstance(mapping, Mapping) and mapping.get("enabled") is False:
        clean["mapping"] = {"enabled": False}
        for key in MAP_ONLY_GROUPS:
            clean.pop(key, None)
    seq = dict(clean.pop("seq", None) or {})
    seq.pop("seed", None)
    pick = {key: seq.pop(key) for key in SEQUENCE_PICK_KEYS if key in seq}
    if isinstance(pick.get("path"), str):
        pick["path"] = Path(pick["path"].rstrip("/")).name
    return f"{config_hash({**clean, 'seq': seq})}-{config_hash(pick, length=8)}"


def row_of_cell(cell_hash: str) -> str:
    """The row part of a cell_identity() value (the configuration less the sequence)."""
    return str(cell_hash).split("-", 1)[0]


def make_run_id(config_hash_value: str, repeat: int = 0) -> str:
    """The id of one run of a sweep cell: '<config hash>-r<repeat>'."""
    return f"{config_hash_value}-r{int(repeat)}"


def _runs_dir(records_dir: str | Path) -> Path:
    return Path(records_dir) / "runs"


def record_path(records_dir: str | Path, run_id: str) -> Path:
    if not run_id or any(c in run_id for c in "/\\") or run_id.startswith("."):
        raise RecordError(f"run_id {run_id!r} is not a plain file name; use make_run_id(config_hash, repeat)")
    return _runs_dir(records_dir) / f"{run_id}.json"


def finish_run_record(resolved_cfg: Mapping[str, Any], out_dir: str | Path, run_id: str,
                      metrics: dict[str, Any], records_dir: str | Path) -> dict[str, Any]:
    """The last step of every run, ours or a peer's: stamp `metrics` with its provenance, config hash and cell hash,
    write `out_dir/metrics.json` and append it to the records folder. -> the stamped metrics. Called last, so a
    complete record means a complete run."""
    metrics["provenance"] = provenance()
    metrics["config_hash"] = run_id
    metrics["cell_hash"] = cell_identity(resolved_cfg)
    write_json_atomic(Path(out_dir) / "metrics.json", metrics)
    append_record(records_dir, metrics)
    return metrics


def append_record(records_dir: str | Path, row: Mapping[str, Any]) -> Path:
    """Store one run's record as `records_dir/runs/<run_id>.json`, atomically; returns the file.

    `row["run_id"]` is used when present, else it is made from `row["config_hash"]` and `row.get("repeat", 0)`.
    Writing the same run_id again replaces the record (a rerun of a cell never duplicates a row).
    """
    row = dict(row)
    if not row.get("run_id"):
        if not row.get("config_hash"):
            raise RecordError("a run record needs 'run_id' or 'config_hash' (see dy3dgs.report.records.config_hash)")
        row["run_id"] = make_run_id(row["config_hash"], row.get("repeat", 0))
    row.setdefault("recorded_at", datetime.now(timezone.utc).isoformat(timespec="seconds"))
    return write_json_atomic(record_path(records_dir, row["run_id"]), row)


def load_record(records_dir: str | Path, run_id: str) -> dict | None:
    """The stored record of `run_id`, or None when there is none (or it cannot be parsed)."""
    path = record_path(records_dir, run_id)
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (FileNotFoundError, json.JSONDecodeError):
        return None


def is_complete(records_dir: str | Path, run_id: str) -> bool:
    """True when `run_id` has a record whose status is 'ok' or 'failed': its sweep cell is done."""
    record = load_record(records_dir, run_id)
    return record is not None and record.get("status") in COMPLETE_STATUSES


def _flatten(row: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    flat: dict[str, Any] = {}
    for key, value in row.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(_flatten(value, prefix=f"{name}."))
        else:
            flat[name] = value
    return flat


def _record_files(records_dir: Path) -> list[dict]:
    """The records of `records_dir/runs/*.json`, each with its run_id; unreadable files skipped with a warning."""
    rows = []
    runs = _runs_dir(records_dir)
    for path in sorted(runs.glob("*.json")) if runs.is_dir() else []:
        if path.name.startswith("."):
            continue
        try:
            record = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as exc:
            warnings.warn(f"skipping unreadable run record {path}: {exc}", stacklevel=3)
            continue
        if not isinstance(record, dict):
            warnings.warn(f"skipping run record {path}: not a JSON object", stacklevel=3)
            continue
        record.setdefault("run_id", path.stem)
        rows.append(_with_cell_hash(record))
    return rows


def _with_cell_hash(record: dict) -> dict:
    """`record` with a cell_hash: its own, else cell_identity() of the config.yaml in its run folder (written
    resolved by every run) when that folder is on this machine; else unchanged (the tables then treat the run as
    a cell of its own: nothing shows which others share its configuration)."""
    if record.get("cell_hash") or not record.get("run_dir"):
        return record
    config = Path(str(record["run_dir"])) / "config.yaml"
    try:
        import yaml

        cfg = yaml.safe_load(config.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return record
    if isinstance(cfg, dict):
        record["cell_hash"] = cell_identity(cfg)
    return record


def read_jsonl(path: str | Path) -> list[dict]:
    """The records of one exported JSON Lines file (one record per line). These files are committed data, so a
    bad line is an error naming the file and line, not a warning."""
    path = Path(path)
    rows = []
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError as exc:
            raise RecordError(f"{path}:{number}: not a JSON record ({exc.msg}); re-export it with "
                              "`python -m dy3dgs.report.records export`") from None
        if not isinstance(record, dict) or not record.get("run_id"):
            raise RecordError(f"{path}:{number}: a record must be a JSON object with a run_id")
        rows.append(record)
    return rows


def raw_records(*sources: str | Path) -> list[dict]:
    """The unflattened records of every source, in source order. A source is a records folder (its `runs/*.json`,
    as runs write them), a `.jsonl` file, or a folder of `.jsonl` files (`results/records/`); a folder may be both.
    Absent sources give nothing."""
    rows: list[dict] = []
    for source in sources:
        source = Path(source)
        if source.is_file():
            rows += read_jsonl(source)
        elif source.is_dir():
            rows += _record_files(source)
            for path in sorted(source.glob("*.jsonl")):
                rows += read_jsonl(path)
    return rows


def read_records(*sources: str | Path):
    """All run records of the `sources` (see raw_records) as a pandas DataFrame, one row per run_id (the last one
    recorded wins), nested dicts flattened (`variant.mask`, `provenance.git_commit`, ...). Unparseable run files
    are skipped with a warning; temp files of writers still at work are ignored. No records: an empty DataFrame."""
    import pandas as pd

    frame = pd.DataFrame([_flatten(record) for record in raw_records(*sources)])
    if frame.empty:
        return frame
    # One row per run: a record file copied under another name, or in a folder and its export, counts once.
    sort_key = "recorded_at" if "recorded_at" in frame else "run_id"
    frame = frame.sort_values(sort_key, kind="stable").drop_duplicates("run_id", keep="last")
    return frame.reset_index(drop=True)


# Fields an export leaves out: where the run's folder was on the machine that made it (not in a clone).
EXPORT_DROP = ("run_dir",)


def _jsonl_line(record: Mapping[str, Any]) -> str:
    clean = {k: v for k, v in _json_safe(record).items() if k not in EXPORT_DROP}
    return json.dumps(clean, sort_keys=True, separators=(",", ":"), allow_nan=False)


def export_records(records_dir: str | Path, out_file: str | Path) -> tuple[Path, int]:
    """Merge the complete records (ok or failed) of `records_dir/runs/` into the JSON Lines file `out_file`
    (e.g. results/records/synthetic.jsonl): a run already in the file is replaced, others are kept; lines sorted
    by run_id, keys sorted, so the file changes only where the runs do. Returns (file, records exported)."""
    records_dir, out_file = Path(records_dir), Path(out_file)
    if not _runs_dir(records_dir).is_dir():
        raise RecordError(f"{records_dir} has no runs/ folder; pass the records_dir the runs wrote to "
                          "(config `records_dir`, default ./records)")
    new = [r for r in _record_files(records_dir) if r.get("status") in COMPLETE_STATUSES]
    if not new:
        raise RecordError(f"{records_dir}/runs has no complete (ok or failed) records to export")
    merged = {r["run_id"]: r for r in (read_jsonl(out_file) if out_file.is_file() else [])}
    merged.update({r["run_id"]: r for r in new})
    text = "".join(_jsonl_line(merged[run_id]) + "\n" for run_id in sorted(merged))
    return write_text_atomic(out_file, text), len(new)


def write_runs_csv(records_dir: str | Path) -> Path:
    """Regenerate `records_dir/runs.csv` (the records of its runs/ folder, one row each) atomically; returns its
    path."""
    frame = read_records(records_dir)
    return write_text_atomic(Path(records_dir) / "runs.csv", frame.to_csv(index=False))


def _git(args: list[str], cwd: Path) -> str | None:
    try:
        out = subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, timeout=10, check=True)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip()


def _device() -> str:
    """'cpu', or the CUDA device name when torch is loaded and sees a GPU (an unloaded torch used no GPU)."""
    torch = sys.modules.get("torch")
    try:
        if torch is not None and torch.cuda.is_available():
            return torch.cuda.get_device_name(torch.cuda.current_device())
    except Exception:  # a broken CUDA set-up still records the run, as a CPU run
        pass
    return "cpu"


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _torch_version() -> str:
    torch = sys.modules.get("torch")
    if torch is not None:
        return str(torch.__version__)
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("torch")
    except PackageNotFoundError:
        return "absent"


# the libraries whose numerics a trajectory depends on besides torch (pyproject pins only their lower bounds, so a
# fresh install takes the newest release: session 23 found single monocular runs of the walking scene several cm
# apart between two installs of the same commit, the static scene's identical)
NUMERIC_LIBRARIES = ("numpy", "scipy", "opencv-python-headless", "numba")


def _library_versions() -> str:
    """'numpy 2.4.6, scipy 1.17.1, ...' for NUMERIC_LIBRARIES ('absent' where one is not installed)."""
    from importlib.metadata import PackageNotFoundError, version

    parts = []
    for name in NUMERIC_LIBRARIES:
        try:
            parts.append(f"{name} {version(name)}")
        except PackageNotFoundError:
            parts.append(f"{name} absent")
    return ", ".join(parts)


def provenance(repo: str | Path | None = None) -> dict[str, Any]:
    """Where and with what a run was made: git_commit ("unknown" outside a checkout), dirty (tracked files
    modified), device ("cpu" or the CUDA device name), cpu (model name), date (ISO 8601, UTC), host, python,
    torch, libraries (the versions of NUMERIC_LIBRARIES)."""
    repo = Path(repo) if repo is not None else Path(__file__).resolve().parents[2]
    commit = _git(["rev-parse", "HEAD"], repo)
    status = _git(["status", "--porcelain", "--untracked-files=no"], repo) if commit else None
    return {
        "git_commit": commit or "unknown",
        "dirty": bool(status),
        "device": _device(),
        "cpu": _cpu_model(),
        "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "host": socket.gethostname(),
        "python": platform.python_version(),
        "torch": _torch_version(),
        "libraries": _library_versions(),
    }


def main(argv: list[str] | None = None) -> int:
    """`python -m dy3dgs.report.records export RECORDS_DIR --experiment NAME [--out results/records]`."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m dy3dgs.report.records",
                                     description="Export a local records folder into results/records/<NAME>.jsonl")
    commands = parser.add_subparsers(dest="command", required=True)
    export = commands.add_parser("export", help="merge the complete records of a folder into <out>/<NAME>.jsonl")
    export.add_argument("records", help="records folder the runs wrote to (config `records_dir`)")
    export.add_argument("--experiment", required=True, help="file name under --out, e.g. synthetic, peers")
    export.add_argument("--out", default="results/records", help="folder of the committed records")
    args = parser.parse_args(argv)
    if not args.experiment or any(c in args.experiment for c in "/\\") or args.experiment.startswith("."):
        print(f"error: --experiment {args.experiment!r} must be a plain name such as synthetic", file=sys.stderr)
        return 2
    try:
        path, count = export_records(args.records, Path(args.out) / f"{args.experiment}.jsonl")
    except RecordError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"exported {count} records from {args.records}/runs to {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
