"""From run records to table cells: canonical sequence names, what data a run saw, rows of one configuration.

`prepare_records(read_records(...))` gives one row per run with the columns the tables and plots use:
`sequence` (canonical: tum_fr3_walking_xyz, bonn_balloon2, synth_walking, ...), `data_kind` (real | synthetic |
unknown), `table_dataset` (the table a run belongs in: tum | bonn | shibuya | other for real recordings,
synthetic for our generator's frames whatever their name, unknown for neither), `column` (the sequence, marked
when it is a synthetic stand-in under a real sequence's name), `status`, `variant_<axis>` for every axis
(`variant_method`: dy3dgs or a peer such as dso), `cell` / `row` (the configuration, from the record's
`cell_hash`), `seed_key` (the generator seed, None for recordings) and the provenance columns.

`assign_rows` gives every run its table row (one configuration) and label; `cells_by_row` turns the runs of one
row on one sequence into a `Cell` (mean, sample std, runs, failures, the generator seeds it covers).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np

from dy3dgs.report.records import row_of_cell

VARIANT_AXES = ("method", "mask", "pose", "flow", "depth", "loss", "renderer")
# The method axis: ours, or a peer run through the same harness. Old records have no method: ours.
OURS = "dy3dgs"
PEER_NAMES = {"dso": "DSO"}
# Axes always named in a measured row's label; others only when they vary among the rows of a table.
LABEL_AXES = ("mask", "pose")
REAL, SYNTHETIC, UNKNOWN = "real", "synthetic", "unknown"
STAND_IN = " (synthetic stand-in)"
MEASURED_PREFIX = "Ours"

# Statuses: "ok" counts, "failed" is a tracking failure ("X"); anything else (skipped, partial) is not a result.
OK, FAILED = "ok", "failed"

_SHIBUYA_ENVS = ("standing01", "standing02", "roadcrossing03", "roadcrossing04", "roadcrossing05",
                 "roadcrossing06", "roadcrossing07")

# The order sequences appear in within each dataset's table (the papers' order first, companions after).
SEQUENCE_ORDER = (
    "tum_fr3_walking_xyz", "tum_fr3_walking_halfsphere", "tum_fr3_walking_static", "tum_fr3_sitting_halfsphere",
    "tum_fr3_sitting_xyz", "tum_fr3_sitting_rpy", "tum_fr3_walking_rpy", "tum_fr3_sitting_static",
    "bonn_balloon", "bonn_balloon2", "bonn_person_tracking", "bonn_person_tracking2",
    "bonn_moving_nonobstructing_box", "bonn_moving_nonobstructing_box2", "bonn_crowd", "bonn_crowd2",
    *(f"shibuya_{env}" for env in _SHIBUYA_ENVS),
    "synth_walking", "synth_balloon", "synth_box", "synth_static_camera_person", "synth_static",
)


def canonical_sequence(name: str) -> str:
    """A sequence name as the tables know it, from a conf/seq name or a publisher's folder name:
    'rgbd_dataset_freiburg3_walking_xyz' -> 'tum_fr3_walking_xyz', 'rgbd_bonn_balloon2' -> 'bonn_balloon2',
    'RoadCrossing03' -> 'shibuya_roadcrossing03'; names already canonical are returned unchanged."""
    text = str(name).strip().rstrip("/").split("/")[-1]
    lower = text.lower()
    match = re.fullmatch(r"rgbd_dataset_freiburg(\d)_(.+)", lower)
    if match:
        return f"tum_fr{match.group(1)}_{match.group(2)}"
    match = re.fullmatch(r"rgbd_bonn_(.+)", lower)
    if match:
        return f"bonn_{match.group(1)}"
    if lower in _SHIBUYA_ENVS:
        return f"shibuya_{lower}"
    return text


def dataset_of(sequence: str) -> str:
    """'tum' | 'bonn' | 'shibuya' | 'synthetic' | 'other', from a canonical sequence name."""
    for prefix, dataset in (("tum_", "tum"), ("bonn_", "bonn"), ("shibuya_", "shibuya"), ("synth_", "synthetic")):
        if sequence.startswith(prefix):
            return dataset
    return "other"


def sequence_sort_key(sequence: str) -> tuple[int, str]:
    return (SEQUENCE_ORDER.index(sequence), "") if sequence in SEQUENCE_ORDER else (len(SEQUENCE_ORDER), sequence)


def _variant_column(frame, axis: str):
    """The run's component for `axis`, from `variant.<axis>` (nested record) or `variant_<axis>` (flat)."""
    for column in (f"variant.{axis}", f"variant_{axis}"):
        if column in frame:
            return frame[column]
    return None


def data_kind_of(record_kind, sequence: str) -> str:
    """'real' | 'synthetic' as the record says (the generator's marker, read when the run read its frames); for
    records without the field, 'synthetic' for synth_* names and 'unknown' otherwise (never a real table)."""
    if record_kind in (REAL, SYNTHETIC):
        return record_kind
    return SYNTHETIC if sequence.startswith("synth_") else UNKNOWN


def _seed(value) -> int | None:
    return None if value is None or value != value else int(value)


def prepare_records(records):
    """Normalise a read_records() DataFrame for the tables (see the module docstring); returns a new frame."""
    import pandas as pd

    frame = records.copy()
    if frame.empty:
        return pd.DataFrame(columns=["sequence", "dataset", "data_kind", "table_dataset", "column", "status",
                                     "cell", "row", "seed_key", *(f"variant_{a}" for a in VARIANT_AXES)])
    frame["sequence"] = frame["sequence"].map(canonical_sequence) if "sequence" in frame else "unknown"
    frame["dataset"] = frame["sequence"].map(dataset_of)
    kinds = frame["data_kind"] if "data_kind" in frame else [None] * len(frame)
    frame["data_kind"] = [data_kind_of(k, s) for k, s in zip(kinds, frame["sequence"])]
    frame["table_dataset"] = [
        SYNTHETIC if kind == SYNTHETIC else UNKNOWN if kind == UNKNOWN or dataset == "synthetic" else dataset
        for kind, dataset in zip(frame["data_kind"], frame["dataset"])]
    stand_in = (frame["data_kind"] == SYNTHETIC) & (frame["dataset"] != "synthetic")
    frame["column"] = [s + STAND_IN if flag else s for s, flag in zip(frame["sequence"], stand_in)]
    frame["status"] = frame["status"].fillna("") if "status" in frame else OK
    for axis in VARIANT_AXES:
        column = _variant_column(frame, axis)
        default = OURS if axis == "method" else "?"
        frame[f"variant_{axis}"] = column.fillna(default).astype(str) if column is not None else default
    # One cell = one configuration less repeat and seeds (records.cell_identity). A record without a cell_hash
    # cannot show that its runs share a configuration, so each is its own cell and row.
    ids = frame["run_id"] if "run_id" in frame else pd.Series(range(len(frame)), index=frame.index).astype(str)
    cells = frame["cell_hash"] if "cell_hash" in frame else pd.Series([None] * len(frame), index=frame.index)
    frame["cell"] = [c if isinstance(c, str) and c else f"run:{i}" for c, i in zip(cells, ids)]
    frame["row"] = [row_of_cell(c) if not c.startswith("run:") else c for c in frame["cell"]]
    seeds = frame["sequence_seed"] if "sequence_seed" in frame else [None] * len(frame)
    frame["seed_key"] = pd.Series([_seed(v) for v in seeds], index=frame.index, dtype=object)
    if "row_label" not in frame:
        frame["row_label"] = None
    return frame


def _base_label(row, always: Sequence[str], varying: Sequence[str], prefix: str) -> str:
    if isinstance(row.get("row_label"), str) and row["row_label"]:
        return row["row_label"]
    method = row["variant_method"]
    if method != OURS:
        return PEER_NAMES.get(method, method)
    core = "+".join(str(row[f"variant_{a}"]) for a in always)
    extra = ", ".join(f"{a}={row[f'variant_{a}']}" for a in varying)
    return f"{prefix} ({core}{', ' + extra if extra else ''})"


def assign_rows(frame, always: Sequence[str] = LABEL_AXES, prefix: str = MEASURED_PREFIX):
    """`frame` with `_row` (the table row: one configuration) and `_label` (its name) for every run.

    Runs share a row when their records' cell hashes share the row part (same configuration, any sequence).
    Should two configurations meet on one sequence under one row part (only a sequence-picking setting differs),
    the second becomes a row of its own. A label names the `always` axes plus any other axis that varies within
    `frame` ('Ours (fused+single_pass, depth=sensor)'), or the record's `row_label`; rows that would share a label
    (they differ in a setting no axis names, e.g. `seq.frames`) get the first 8 characters of their row hash
    ('Ours (fused+single_pass) [config 1a2b3c4d]', the CSV's `cell_hash` column holds them whole) - unless they
    never meet on a sequence: then they are one row (`_merge_disjoint_rows`)."""
    work = frame.copy()
    if work.empty:
        return work.assign(_row=[], _label=[])
    rows = list(work["row"])
    for (_, _), group in work.groupby(["row", "column"], sort=False):
        cells = list(dict.fromkeys(group["cell"]))
        for extra in cells[1:]:
            for index in group.index[group["cell"] == extra]:
                rows[work.index.get_loc(index)] = f"{group['row'].iloc[0]}|{extra}"
    work["_row"] = rows
    ours = work[work["variant_method"] == OURS]  # a peer's axes ("none") say nothing about our variants
    varying = [a for a in VARIANT_AXES
               if a not in always and a != "method" and ours[f"variant_{a}"].nunique() > 1]
    base = {}
    for row_key, group in work.groupby("_row", sort=False):
        base[row_key] = _base_label(group.iloc[0], always, varying, prefix)
    merged = _merge_disjoint_rows(work, base)
    if merged:
        work["_row"] = work["_row"].map(lambda key: merged.get(key, key))
        base = {key: label for key, label in base.items() if key not in merged}
    labels = dict(base)
    for label in {label for label in base.values() if list(base.values()).count(label) > 1}:
        keys = [key for key, value in base.items() if value == label]
        short = {key: key.split("|")[-1].replace("run:", "") for key in keys}
        # the shortest prefix (8 characters at least) that still tells these rows apart
        width = next((w for w in range(8, max(map(len, short.values())) + 1)
                      if len({v[:w] for v in short.values()}) == len(keys)), None)
        for key in keys:
            labels[key] = f"{label} [config {short[key][:width] if width else key}]"
    work["_label"] = work["_row"].map(labels)
    return work


def _merge_disjoint_rows(work, base: dict[str, str]) -> dict[str, str]:
    """{row key: the row key it joins} for rows that share a label but no sequence (`column`).

    The row hash covers the sequence's settings (its length, camera path) besides the method's, so one variant run
    by two experiments on different sequences - ours on the peers' scenes and on their handheld replays - is two
    configurations, and would be two columns of one table, each half empty. They never meet on a sequence, so one
    row shows both; rows that do meet (a 150- and a 300-frame run on one scene) stay apart. The newest row (latest
    record) is the one the others join, and the table's provenance line names every commit behind it."""
    when = work["recorded_at"].astype(str) if "recorded_at" in work else work["_row"].map(lambda _: "")
    columns = {key: set(group["column"]) for key, group in work.groupby("_row", sort=False)}
    newest = {key: group.max() for key, group in when.groupby(work["_row"], sort=False)}
    merged: dict[str, str] = {}
    for label in sorted(set(base.values())):
        keys = sorted((k for k, v in base.items() if v == label), key=lambda k: newest[k], reverse=True)
        if len(keys) < 2:
            continue
        clusters: list[tuple[str, set]] = []
        for key in keys:
            home = next((c for c in clusters if not (c[1] & columns[key])), None)
            if home is None:
                clusters.append((key, set(columns[key])))
            else:
                home[1].update(columns[key])
                merged[key] = home[0]
    return merged


@dataclass
class Cell:
    """One table cell over the runs of one configuration on one sequence. mean/std in the table's unit (std:
    sample standard deviation, None for a single run; mean of the successful runs); n = successful runs; failed =
    runs that failed (tracking failure); seeds = the generator seeds the runs cover (None: a recording), so
    `runs > len(seeds)` means repeats on the same data; measured = a cell of this repository's runs (published
    cells carry no run counts)."""

    mean: float | None = None
    std: float | None = None
    n: int = 0
    failed: int = 0
    seeds: tuple = ()
    measured: bool = False
    is_average: bool = False  # a row's Avg.: its `seeds` are the seeds of each averaged cell
    on: tuple = ()  # what else the figure depends on, for ranking like with like (speed: data kind and device)

    @property
    def runs(self) -> int:
        return self.n + self.failed

    @property
    def is_failure(self) -> bool:
        return self.n == 0 and self.failed > 0

    @property
    def is_missing(self) -> bool:
        return self.n == 0 and self.failed == 0

    @property
    def rankable(self) -> bool:
        """A number that may be ranked: measured, and no run of the cell failed."""
        return self.measured and self.mean is not None and self.failed == 0 and math.isfinite(self.mean)

    def runs_note(self) -> str:
        """'1 run', '3 repeats' (same data), '3 seeds' (one run per generator seed), '6 runs over 3 seeds'."""
        if not self.measured or self.is_average or not self.runs:
            return ""
        data = len(self.seeds) or 1
        if self.runs == 1:
            return "1 run"
        if data == 1:
            return f"{self.runs} repeats"
        return f"{data} seeds" if self.runs == data else f"{self.runs} runs over {data} seeds"


def aggregate(values: Iterable[float | None], failed: int = 0, seeds: Iterable = (), measured: bool = False,
              median: bool = False) -> Cell:
    """Cell from the metric of each successful run (mean, or the median with `median`, e.g. for a peer that is
    not deterministic); None/NaN (the run has no such figure, e.g. no ground truth) is left out, neither a value
    nor a failure. `failed` = runs that failed; `seeds` = the generator seed of every run (None: a recording)."""
    seed_set = tuple(sorted({_seed(s) for s in seeds}, key=lambda s: (s is None, s if s is not None else 0)))
    clean = [float(v) for v in values if v is not None and not (isinstance(v, float) and math.isnan(v))]
    if not clean:
        return Cell(n=0, failed=failed, seeds=seed_set, measured=measured)
    array = np.asarray(clean)
    std = float(array.std(ddof=1)) if len(array) > 1 else None
    centre = float(np.median(array)) if median else float(array.mean())
    return Cell(mean=centre, std=std, n=len(array), failed=failed, seeds=seed_set, measured=measured)


def _number(value) -> float | None:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return None
    return float(value)


def is_unevaluable(run) -> bool:
    """An ok run whose trajectory could not be evaluated (`evaluation_error`), or that gave fewer than three frames
    a pose (no alignment exists; records before the pipeline said so carry no error): a failure in the tables."""
    if isinstance(run.get("evaluation_error"), str) and bool(run["evaluation_error"]):
        return True
    tracked = run.get("frames_tracked")
    return tracked is not None and tracked == tracked and float(tracked) < 3


def cells_by_row(frame, key_column: str, metric: str, scale: float = 1.0,
                 median: bool = False) -> dict[tuple[str, str], Cell]:
    """{(row, key): Cell} over the runs of an assign_rows() frame whose status is ok or failed, grouped by `_row`
    and by `key_column` (e.g. column); `metric` is scaled by `scale` (e.g. 100 for m -> cm). A failed run counts
    as a failure, and so does an ok run whose trajectory could not be evaluated (`evaluation_error`, e.g. no
    timestamp in common with the ground truth); an ok run without the metric otherwise is left out."""
    out: dict[tuple[str, str], Cell] = {}
    if frame.empty:
        return out
    work = frame[frame["status"].isin([OK, FAILED])]
    for (row, key), group in work.groupby(["_row", key_column], sort=False):
        values, failed = [], int((group["status"] == FAILED).sum())
        for _, run in group[group["status"] == OK].iterrows():
            value = _number(run.get(metric))
            if value is None and is_unevaluable(run):
                failed += 1
            values.append(None if value is None else value * scale)
        out[(row, key)] = aggregate(values, failed=failed, seeds=group["seed_key"], measured=True, median=median)
    return out


def provenance_of(frame) -> dict[str, str]:
    """Provenance of the runs behind one row: cell hashes, config hashes, git commits ('+dirty' when the checkout had
    uncommitted changes), devices ('cpu' or the GPU name), CPU models, dates (';'-joined, unique), number of runs."""

    def joined(column: str) -> str:
        if column not in frame:
            return ""
        values = [str(v) for v in frame[column].dropna().unique() if str(v)]
        return ";".join(sorted(values))

    dates = sorted(str(v) for v in frame.get("provenance.date", []) if isinstance(v, str))
    commits = set()
    if "provenance.git_commit" in frame:
        dirty = frame["provenance.dirty"] if "provenance.dirty" in frame else [False] * len(frame)
        for commit, is_dirty in zip(frame["provenance.git_commit"], dirty):
            if isinstance(commit, str) and commit:
                # a run from a checkout with uncommitted changes is not fully reproducible from the commit alone
                commits.add(f"{commit}+dirty" if is_dirty is True else commit)
    return {
        "cell_hash": joined("cell_hash"),
        "config_hash": joined("config_hash"),
        "git_commit": ";".join(sorted(commits)),
        "device": joined("provenance.device"),
        "cpu": joined("provenance.cpu"),
        "date": f"{dates[0]}..{dates[-1]}" if len(dates) > 1 and dates[0] != dates[-1] else (dates[0] if dates else ""),
        "runs": str(len(frame)),
    }


@dataclass
class Superseded:
    """The runs `drop_superseded` left out: how many runs, of how many configurations, on which sequences."""

    runs: int = 0
    configurations: int = 0
    sequences: tuple = ()

    def line(self) -> str:
        """One README sentence, '' when nothing was left out."""
        if not self.runs:
            return ""
        return (f"Superseded runs left out: {self.runs} runs of {self.configurations} older configurations (on "
                f"{', '.join(self.sequences)}), each re-run later under the same variant on the same sequence "
                "from another commit; their records stay in the records files (`--all-configurations` shows them).")


def drop_superseded(frame):
    """(`frame` without the runs of superseded configurations, Superseded) from a prepare_records() frame.

    A table row is one configuration, and a default that changes between commits makes a new one: without this,
    every re-run of the same variant adds a column beside the old ones and a reader cannot tell which is today's.
    A configuration's runs are superseded where the same measurement was made again later: another configuration
    of the same variant (the same `variant_<axis>` values and row label) on the same sequence, generator seed,
    sequence length and footing (Gaussian map on or off), recorded entirely after them, from commits they share
    none of. Configurations run at the same commit, or in overlapping time, are all kept, with their
    `[config ...]` labels: they differ in some setting on purpose."""
    if not len(frame) or "recorded_at" not in frame:
        return frame, Superseded()
    commits = frame["provenance.git_commit"] if "provenance.git_commit" in frame else [None] * len(frame)
    gaussians = frame["gaussians"] if "gaussians" in frame else [None] * len(frame)
    length = frame["frames_in_sequence"] if "frames_in_sequence" in frame else [None] * len(frame)
    work = frame.assign(
        _commit=[str(c) if isinstance(c, str) else "" for c in commits],
        _when=frame["recorded_at"].astype(str),
        _label_key=frame["row_label"].map(lambda v: v if isinstance(v, str) else ""),
        _mapped=[g is not None and g == g for g in gaussians],
        _length=[-1 if v is None or v != v else int(v) for v in length],
        _seed=frame["seed_key"].map(lambda v: -1 if v is None else int(v)))
    keys = [*(f"variant_{a}" for a in VARIANT_AXES), "_label_key", "column", "_seed", "_length", "_mapped"]
    drop = np.zeros(len(work), bool)
    gone_rows, gone_sequences = set(), set()
    for _, group in work.groupby(keys, sort=False):
        spans = {row: (runs["_when"].min(), runs["_when"].max(), set(runs["_commit"]) - {""})
                 for row, runs in group.groupby("row", sort=False)}
        if len(spans) < 2:
            continue
        newest = max(spans, key=lambda r: spans[r][1])
        first_new, _, new_commits = spans[newest]
        for row, (_, last, row_commits) in spans.items():
            if row != newest and last < first_new and row_commits and not (row_commits & new_commits):
                drop |= work.index.isin(group.index[group["row"] == row])
                gone_rows.add(row)
                gone_sequences.add(str(group["column"].iloc[0]))
    kept = frame[~drop]
    return kept, Superseded(runs=int(drop.sum()), configurations=len(gone_rows),
                            sequences=tuple(sorted(gone_sequences, key=sequence_sort_key)))
