"""`make tables`: the paper's tables from the run records, as CSV, LaTeX (booktabs) and Markdown.

    python -m dy3dgs.report.tables [--records SRC ...] [--out results] [--metric ate_rmse_kf_m] [--figures]

The records are the committed ones (`results/records/*.jsonl`, the default) plus any local records folder named
with --records (`make tables RECORDS=records`). Tables (rows = configurations, columns = sequences, plus Avg.):
`tum`, `bonn` (ATE RMSE in cm; the paper's published rows beside the measured ones), `ablation` (the fusion
ablation: rows = dynamic-mask strategy), `speed`, `synthetic` (our generated sequences, stand-ins under a real
name included and labelled), `synthetic_mask_iou`, `shibuya` when it has runs, and `peers` (dy3dgs against DSO,
see dy3dgs.report.peers). Real tables take runs on real recordings only (the record's `data_kind`).

A row is one configuration (the records' `cell_hash`, records.cell_identity): repeats and generator seeds of it
are one cell, shown as mean ± sample std with how many runs and whether they are repeats (same data) or seeds
(different data). A cell whose runs all failed is "X"; one with some failed runs shows the mean of the others
with "(k/n X)" and is not ranked; an Avg. over a cell with a failed run is no number. The best three measured
values per column (among measured rows on the same generator seeds; published rows are shown, not ranked) are
marked: 1st \\textbf / **bold**, 2nd \\underline / <ins>underline</ins>, 3rd \\textit / *italic* (ranked on the
printed value); the CSV has a `<column>_rank` column instead. Every measured row carries its provenance (cell
and config hashes, git commit, '+dirty' when made from a checkout with uncommitted changes, device, date).
ATE follows the seed paper's protocol by default: keyframes only (`ate_rmse_kf_m`); all frames go to
`*_allframes.*`. The output holds nothing but what the records hold, so the same records give the same bytes.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

from dy3dgs.report import collate
from dy3dgs.report.collate import Cell
from dy3dgs.report.published import FAILURE, PublishedTable, available_tables, load_published
from dy3dgs.report.records import read_records, write_bytes_atomic, write_runs_csv, write_text_atomic

REPO = Path(__file__).resolve().parents[2]
COMMITTED_RECORDS = REPO / "results" / "records"

AVG = "avg"
HIGHLIGHT_LATEX = {1: r"\textbf{%s}", 2: r"\underline{%s}", 3: r"\textit{%s}"}
HIGHLIGHT_MARKDOWN = {1: "**%s**", 2: "<ins>%s</ins>", 3: "*%s*"}
MEASURED_GROUP = "Measured (this repository)"


@dataclass
class Column:
    key: str  # sequence name, record field, or AVG
    header: str
    higher_is_better: bool = False


@dataclass
class Row:
    method: str
    group: str
    published: bool
    cells: dict[str, Cell]
    provenance: dict[str, str] = field(default_factory=dict)
    source: str = ""


@dataclass
class Table:
    name: str
    title: str
    unit: str
    columns: list[Column]
    rows: list[Row]
    decimals: int = 1
    notes: list[str] = field(default_factory=list)
    fill: str = ""  # the command whose records fill the measured rows (said where there are none)
    provenance: str = ""  # one line over the table's measured runs (commits, '+dirty', devices)

    def ranks(self) -> dict[tuple[int, str], int]:
        """{(row index, column key): 1 | 2 | 3} for the best three printed values of each column, among the
        measured cells without a failed run that cover the same generator seeds as most such cells of the column
        (same data); published rows and columns with fewer than two comparable cells are not ranked."""
        out: dict[tuple[int, str], int] = {}
        for column in self.columns:
            candidates = {index: row.cells[column.key] for index, row in enumerate(self.rows)
                          if not row.published and column.key in row.cells and row.cells[column.key].rankable}
            data = [repr((cell.on, cell.seeds)) for cell in candidates.values()]
            if not data:
                continue
            common = max(sorted(set(data)), key=data.count)
            printed = {index: round(cell.mean, self.decimals) for index, cell in candidates.items()
                       if repr((cell.on, cell.seeds)) == common}
            if len(printed) < 2:
                continue
            best = sorted(set(printed.values()), reverse=column.higher_is_better)[:3]
            for index, value in printed.items():
                if value in best:
                    out[(index, column.key)] = best.index(value) + 1
        return out


# ---------------------------------------------------------------------------------------------------- building

def _published_cell(value) -> Cell:
    if value is None:
        return Cell()
    if value == FAILURE:
        return Cell(failed=1)
    return Cell(mean=float(value), n=1)


def _published_rows(published: PublishedTable | None, keys: list[str]) -> list[Row]:
    if published is None:
        return []
    rows = []
    for prow in published.rows:
        cells = {key: _published_cell(prow.values.get(key)) for key in keys}
        cells[AVG] = _published_cell(prow.avg)
        group = prow.group if "published" in prow.group.lower() else f"{prow.group} (published)"
        rows.append(Row(method=prow.method, group=group, published=True, cells=cells,
                        source=f"{published.source.get('url', '')} {published.source.get('table', '')}".strip()))
    return rows


def _average(cells: list[Cell]) -> Cell:
    """Avg. of a measured row over the table's Avg. columns: the mean of its cell means when every column has
    one and no run failed; no number when a column had a failed run (X when one failed on every run, else
    "(k/n X)" over the averaged runs); "-" when a column was not run (an Avg. over fewer sequences would not
    compare with the others)."""
    seeds = tuple(c.seeds for c in cells)
    if any(c.failed for c in cells):
        return Cell(n=0 if any(c.is_failure for c in cells) else sum(c.n for c in cells),
                    failed=sum(c.failed for c in cells), seeds=seeds, measured=True, is_average=True)
    if not cells or any(c.mean is None for c in cells):
        return Cell()
    return Cell(mean=float(sum(c.mean for c in cells) / len(cells)), n=sum(c.n for c in cells), seeds=seeds,
                measured=True, is_average=True)


def _short_header(sequence: str) -> str:
    if sequence.endswith(collate.STAND_IN):  # a real sequence's name on generated frames: named in full
        return sequence
    for prefix in ("tum_", "bonn_", "shibuya_", "synth_"):
        if sequence.startswith(prefix):
            return sequence[len(prefix):]
    return sequence


def _measured_rows(runs, keys: list[str], avg_keys: list[str], metric: str, scale: float,
                   always=collate.LABEL_AXES) -> list[Row]:
    """One row per configuration (collate.assign_rows) over the `keys` columns, with Avg. over `avg_keys`."""
    work = collate.assign_rows(runs, always=always)
    cells = collate.cells_by_row(work, "column", metric, scale)
    rows = []
    for row_key, members in work.groupby("_row", sort=False):
        row_cells = {key: cells.get((row_key, key), Cell()) for key in keys}
        if all(c.is_missing for c in row_cells.values()):
            continue
        row_cells[AVG] = _average([row_cells[k] for k in avg_keys])
        rows.append(Row(method=members["_label"].iloc[0], group=MEASURED_GROUP, published=False, cells=row_cells,
                        provenance=collate.provenance_of(members)))
    rows.sort(key=lambda r: r.method)
    return rows


def provenance_line(runs) -> str:
    """'N runs (k failed) at commit(s) ...; device(s) ...' over the complete runs of a table, saying when any was
    made from a checkout with uncommitted changes; '' for no runs."""
    runs = runs[runs["status"].isin([collate.OK, collate.FAILED])] if len(runs) else runs
    if not len(runs):
        return ""
    info = collate.provenance_of(runs)
    commits = info["git_commit"].split(";") if info["git_commit"] else []
    failed = int((runs["status"] == collate.FAILED).sum())
    text = (f"{len(runs)} runs{f' ({failed} failed)' if failed else ''} from commit(s) "
            f"{', '.join(_short_commits(c) for c in commits) or 'unknown'}; device(s) {info['device'] or 'unknown'}")
    if any(c.endswith("+dirty") for c in commits):
        text += ("; runs marked +dirty were made from a checkout with uncommitted changes (the commit alone does not "
                 "reproduce them)")
    return text


def _kind_notes(runs) -> list[str]:
    stand_ins = sorted(set(runs.loc[runs["column"].str.endswith(collate.STAND_IN), "sequence"])) if len(runs) else []
    if not stand_ins:
        return []
    return [f"Columns marked{collate.STAND_IN} ({', '.join(stand_ins)}): our generator's frames under a real "
            "sequence's name (their records say `data_kind: synthetic`); they are not that recording."]


FILL = {
    "tum": "make ablation experiment=paper_tum",
    "bonn": "make ablation experiment=paper_bonn",
    "shibuya": "make ablation experiment=paper_shibuya",
    "synthetic": "make ablation experiment=synthetic launcher=parallel",
    "ablation": "make ablation experiment=synthetic launcher=parallel",
    "speed": "make ablation experiment=paper_speed",
}


def _complete(frame):
    """The runs that are results (ok or failed) on data whose kind is known."""
    if not len(frame):
        return frame
    return frame[frame["status"].isin([collate.OK, collate.FAILED]) & (frame["table_dataset"] != collate.UNKNOWN)]


def ate_table(frame, dataset: str, published: PublishedTable | None, metric: str, name: str, title: str,
              decimals: int = 1) -> Table:
    """Rows = methods (published first, then measured), columns = the dataset's sequences (the paper's columns
    first, then any other sequence with runs), plus Avg.; ATE in cm. Only runs whose data is `dataset` (real
    recordings for tum/bonn/shibuya; our generator's frames, stand-ins included, for synthetic). Measured Avg. is
    over the paper's columns when the paper has this table, else over all columns."""
    runs = _complete(frame)
    runs = runs[runs["table_dataset"] == dataset] if len(runs) else runs
    paper_keys = published.keys if published is not None else []
    present = sorted(set(runs["column"]) - set(paper_keys), key=collate.sequence_sort_key) if len(runs) else []
    keys = paper_keys + present
    headers = {c["sequence"]: c["paper"] for c in (published.columns if published is not None else [])}
    columns = [Column(k, headers.get(k, _short_header(k))) for k in keys] + [Column(AVG, "Avg.")]
    rows = _published_rows(published, keys)
    if len(runs):
        rows += _measured_rows(runs, keys, paper_keys or keys, metric, 100.0)
    notes = [f"ATE RMSE in cm ({'keyframes only' if metric.endswith('_kf_m') else 'all frames'}, "
             f"field `{metric}`); lower is better."]
    if dataset != "synthetic":
        notes.append("Measured rows: runs on the real recordings only (records with `data_kind: real`).")
    if published is not None:
        notes.append(f"Published rows (shown, not ranked): {published.citation}, {published.source.get('table', '')}"
                     f"{'' if metric.endswith('_kf_m') else ' (keyframes only, as the paper evaluates)'}.")
        notes += [f"Column {c['paper']}: {c['note']}." for c in published.columns if c.get("note")]
    notes += _kind_notes(runs)
    return Table(name=name, title=title, unit="cm", columns=columns, rows=rows, decimals=decimals, notes=notes,
                 fill=FILL.get(dataset, ""), provenance=provenance_line(runs))


def ablation_table(frame, published: PublishedTable | None, metric: str) -> Table:
    """The fusion ablation: rows = our dynamic-mask strategies (crossed with any other axis that varies), columns
    = every sequence with runs of ours (synthetic and real, stand-ins labelled), plus Avg.; the paper's rows give
    only its Avg. (AirDOS-Shibuya)."""
    runs = _complete(frame)
    runs = runs[runs["variant_method"] == collate.OURS] if len(runs) else runs
    keys = sorted(set(runs["column"]), key=collate.sequence_sort_key) if len(runs) else []
    columns = [Column(k, k) for k in keys] + [Column(AVG, "Avg.")]
    rows = _published_rows(published, keys)
    if len(runs):
        mask_order = {"none": 0, "flow": 1, "depth": 2, "fused": 3}
        measured = _measured_rows(runs, keys, keys, metric, 100.0, always=("mask",))
        rows += sorted(measured, key=lambda r: (mask_order.get(r.method.split("(")[-1].split(",")[0].rstrip(")"), 9),
                                                r.method))
    notes = [f"ATE RMSE in cm (field `{metric}`) per dynamic-mask strategy; lower is better."]
    if published is not None:
        notes.append(f"Published rows (shown, not ranked): {published.citation}, {published.source.get('table', '')} "
                     "(average over five AirDOS-Shibuya scenes, five runs each).")
    if len(runs) and ((runs["variant_mask"] == "depth") & (runs["variant_depth"] != "sensor")).any():
        notes.append("`mask=depth` without sensor depth (depth=map) has no depth cue from a network: in monocular "
                     "runs it is the static-world baseline, not the paper's depth mask.")
    notes += _kind_notes(runs)
    return Table(name="ablation", title="Fusion mask ablation", unit="cm", columns=columns, rows=rows, notes=notes,
                 fill=FILL["ablation"], provenance=provenance_line(runs))


SPEED_COLUMNS = (
    Column("tracking_fps", "Tracking (FPS)", higher_is_better=True),
    Column("fps_end_to_end", "End-to-end (FPS)", higher_is_better=True),
    Column("mapping_ms_per_kf", "Mapping (ms/KF)"),
    Column("network_update_ms", "Network update (ms)"),
    Column("cuda_mem_peak_mb", "GPU memory (MB)"),
    Column("mem_peak_mb", "Peak RSS (MB)"),
)


def _latest_code(members):
    """The runs of `members` made at the commit of their newest run. A configuration keeps its cell identity
    across code changes that leave its results alone (a faster tracker), so its ATE may pool runs of several
    commits, its speed may not."""
    if "provenance.git_commit" not in members or "provenance.date" not in members:
        return members
    dates = members["provenance.date"].fillna("")
    newest = members.loc[dates.idxmax(), "provenance.git_commit"] if len(members) else None
    return members[members["provenance.git_commit"] == newest] if newest is not None else members


def speed_table(frame, published: PublishedTable | None) -> Table:
    """Rows = (configuration, data, device) over the successful runs of their newest commit (`_latest_code`);
    columns = speed and memory fields."""
    keys = [c.key for c in SPEED_COLUMNS]
    rows = _published_rows(published, keys)
    for row in rows:
        row.cells.pop(AVG, None)
    runs = _complete(frame)
    runs = runs[runs["status"] == collate.OK] if len(runs) else runs
    if len(runs):
        work = collate.assign_rows(runs)
        device = work["provenance.device"].fillna("?") if "provenance.device" in work else "?"
        work["_speed_row"] = work["_label"] + " on " + work["table_dataset"] + " [" + device + "]"
        for label in sorted(dict.fromkeys(work["_speed_row"])):
            members = _latest_code(work[work["_speed_row"] == label])
            cells = {}
            for key in keys:
                values = members[key].tolist() if key in members else []
                cell = collate.aggregate([v for v in values if v is not None and not _isnan(v)],
                                         seeds=members["seed_key"], measured=True)
                cell.on = (label.split(" on ", 1)[1],)  # rank like with like: same data kind and device
                cells[key] = cell if cell.n else Cell()
            rows.append(Row(method=label, group=MEASURED_GROUP, published=False, cells=cells,
                            provenance=collate.provenance_of(members)))
    notes = ["Mean ± std over the successful runs of each configuration on each kind of data and device, made at the "
             "commit of its newest run (older code of the same configuration may have run at another speed); ranked "
             "only among rows on the same data and device. Mapping: ms per keyframe; network update: ms per frame "
             "in the pose/mask updates; GPU memory: CUDA peak allocated; Peak RSS: process resident high-water mark."]
    if published is not None:
        notes.append(f"Published rows (shown, not ranked): {published.citation}, {published.source.get('table', '')}; "
                     "measured by the paper's authors on AirDOS-Shibuya with an RTX 3090 Ti (their memory column is "
                     "printed as MB).")
    return Table(name="speed", title="Operating speed and memory", unit="", columns=list(SPEED_COLUMNS),
                 rows=rows, notes=notes, fill=FILL["speed"], provenance=provenance_line(runs))


def mask_iou_table(frame) -> Table:
    """Dynamic-mask IoU against ground-truth masks (synthetic sequences), rows = our configurations."""
    runs = _complete(frame)
    runs = runs[(runs["table_dataset"] == "synthetic") & (runs["variant_method"] == collate.OURS)] \
        if len(runs) else runs
    keys = sorted(set(runs["column"]), key=collate.sequence_sort_key) if len(runs) else []
    columns = [Column(k, _short_header(k), higher_is_better=True) for k in keys]
    columns.append(Column(AVG, "Avg.", higher_is_better=True))
    rows = []
    if len(runs) and "mask_iou" in runs:
        rows = _measured_rows(runs, keys, keys, "mask_iou", 1.0)
    return Table(name="synthetic_mask_iou", title="Dynamic-mask IoU on synthetic sequences", unit="",
                 columns=columns, rows=rows, decimals=3, fill=FILL["synthetic"], provenance=provenance_line(runs),
                 notes=["IoU of the estimated dynamic mask with the generator's ground-truth mask, pixel counts "
                        "summed over frames; higher is better."])


def _isnan(value) -> bool:
    return isinstance(value, float) and math.isnan(value)


# --------------------------------------------------------------------------------------------------- rendering

def format_cell(cell: Cell | None, decimals: int, pm: str = "±") -> str:
    """'5.8' (published), '5.8 ± 0.3 (3 seeds)', '5.8 (1 run)', '5.8 ± 0.3 (3 seeds, 1/3 X)', '(1/15 X)' (an
    Avg. over a failed run: no number), 'X' (all runs failed) or '-' (no runs)."""
    if cell is None or cell.is_missing:
        return "-"
    if cell.is_failure:
        return "X"
    parts = [note for note in (cell.runs_note(),) if note]
    if cell.failed:
        parts.append(f"{cell.failed}/{cell.runs} X")
    if cell.mean is None:
        return f"({', '.join(parts)})"
    text = f"{cell.mean:.{decimals}f}"
    if cell.std is not None:
        text += f" {pm} {cell.std:.{decimals}f}"
    return text + (f" ({', '.join(parts)})" if parts else "")


PROVENANCE_KEYS = ("cell_hash", "config_hash", "git_commit", "device", "cpu", "date", "runs")


def to_csv(table: Table) -> str:
    """One line per row: method, group, kind, source, then per column <key>_mean ('X' failure or an Avg. that is
    no number, '-' missing), <key>_std, <key>_n (successful runs), <key>_failed, <key>_seeds (generator seeds the
    runs cover, ';'-joined, '-' for a recording), <key>_rank, then the provenance columns."""
    import pandas as pd

    ranks = table.ranks()
    lines = []
    for index, row in enumerate(table.rows):
        line = {"method": row.method, "group": row.group, "kind": "published" if row.published else "measured",
                "source": row.source}
        for column in table.columns:
            cell = row.cells.get(column.key) or Cell()
            if cell.is_missing:
                mean = "-"
            elif cell.mean is None:
                mean = "X"
            else:
                mean = round(cell.mean, 6)
            line[f"{column.key}_mean"] = mean
            line[f"{column.key}_std"] = "" if cell.std is None else round(cell.std, 6)
            line[f"{column.key}_n"] = cell.n
            line[f"{column.key}_failed"] = cell.failed
            line[f"{column.key}_seeds"] = "" if cell.is_average or not cell.measured else \
                ";".join("-" if s is None else str(s) for s in cell.seeds)
            line[f"{column.key}_rank"] = ranks.get((index, column.key), "")
        for key in PROVENANCE_KEYS:
            line[key] = row.provenance.get(key, "")
        lines.append(line)
    if not lines:
        return ",".join(["method", "group", "kind", "source"]) + "\n"
    return pd.DataFrame(lines).to_csv(index=False, lineterminator="\n")


_LATEX_SPECIAL = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_",
                  "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}"}


def latex_escape(text: str) -> str:
    return "".join(_LATEX_SPECIAL.get(ch, ch) for ch in str(text))


def _grouped(table: Table):
    """(group name, [(row index, row)]) in table order."""
    groups: dict[str, list] = {}
    for index, row in enumerate(table.rows):
        groups.setdefault(row.group, []).append((index, row))
    return groups.items()


def to_latex(table: Table) -> str:
    """A booktabs table in the paper's layout: group headings, rows = methods, best three marked."""
    ranks = table.ranks()
    width = 1 + len(table.columns)
    lines = [
        r"\begin{table}[t]",
        r"\centering",
        rf"\caption{{{latex_escape(table.title)}{' [' + table.unit + ']' if table.unit else ''}. "
        r"Best three: \textbf{first}, \underline{second}, \textit{third}; X: tracking failure; -: not available.}",
        rf"\label{{tab:{table.name}}}",
        r"\begin{tabular}{l" + "c" * len(table.columns) + "}",
        r"\toprule",
        "Methods & " + " & ".join(latex_escape(c.header) for c in table.columns) + r" \\",
        r"\midrule",
    ]
    for number, (group, members) in enumerate(_grouped(table)):
        if number:
            lines.append(r"\midrule")
        lines.append(rf"\multicolumn{{{width}}}{{l}}{{\textit{{{latex_escape(group)}}}}} \\")
        for index, row in members:
            cells = []
            for column in table.columns:
                text = latex_escape(format_cell(row.cells.get(column.key), table.decimals, pm="\x00"))
                text = text.replace("\x00", r"$\pm$")
                rank = ranks.get((index, column.key))
                cells.append(HIGHLIGHT_LATEX[rank] % text if rank else text)
            lines.append(latex_escape(row.method) + " & " + " & ".join(cells) + r" \\")
    if not any(not row.published for row in table.rows):
        if table.rows:
            lines.append(r"\midrule")
        text = latex_escape(_no_runs(table).replace("`", ""))  # Markdown code quotes are LaTeX quote marks
        lines.append(rf"\multicolumn{{{width}}}{{l}}{{{text}}} \\")
    lines += [r"\bottomrule", r"\end{tabular}", r"\end{table}"]
    if table.provenance:
        lines.append(f"% measured: {table.provenance}")
    lines.append("")
    return "\n".join(lines)


def _md_escape(text: str) -> str:
    return str(text).replace("|", r"\|")


def _few(joined: str, limit: int = 3, width: int | None = None) -> str:
    """At most `limit` of the ';'-joined values (each cut to `width` characters), then '+n more' (the CSV has
    them all)."""
    values = [v[:width] if width else v for v in joined.split(";") if v]
    shown = ", ".join(values[:limit])
    return shown + (f" +{len(values) - limit} more" if len(values) > limit else "")


def _short_commits(joined: str) -> str:
    """'<40 hex>+dirty;<40 hex>' -> '<12 hex>+dirty;<12 hex>' for the README (the CSV keeps them whole)."""
    return ";".join(c[:12] + ("+dirty" if c.endswith("+dirty") else "") for c in joined.split(";") if c)


def _no_runs(table: Table) -> str:
    """The line that stands for the measured rows of a table the committed records do not fill."""
    text = "no measured runs in the records yet"
    if table.fill:
        experiment = table.fill.split("experiment=", 1)[1].split()[0]
        text += (f"; `{table.fill}`, then `make export-records RECORDS=records EXPERIMENT={experiment}` and "
                 "`make tables` fill them")
    return text


def to_markdown(table: Table) -> str:
    """A GitHub-Markdown table: group rows in italics, best three marked, provenance of measured rows below."""
    ranks = table.ranks()
    header = "| Method | " + " | ".join(_md_escape(c.header) for c in table.columns) + " |"
    lines = [header, "|" + "---|" * (1 + len(table.columns))]
    for group, members in _grouped(table):
        lines.append(f"| *{_md_escape(group)}* |" + " |" * len(table.columns))
        for index, row in members:
            cells = []
            for column in table.columns:
                text = _md_escape(format_cell(row.cells.get(column.key), table.decimals))
                rank = ranks.get((index, column.key))
                cells.append(HIGHLIGHT_MARKDOWN[rank] % text if rank else text)
            lines.append(f"| {_md_escape(row.method)} | " + " | ".join(cells) + " |")
    measured = [row for row in table.rows if not row.published]
    if not measured:
        lines += ["", _no_runs(table) + "."]
    if table.provenance:
        lines += ["", f"Measured: {table.provenance}."]
    if measured:
        lines += ["", "| Measured row | cell hash | git commit | device | date | runs |", "|---|---|---|---|---|---|"]
        for row in measured:
            p = row.provenance
            lines.append(f"| {_md_escape(row.method)} | {_few(p.get('cell_hash', '')) or '(none recorded)'} | "
                         f"{_few(_short_commits(p.get('git_commit', '')))} | "
                         f"{_md_escape(p.get('device', ''))} | {p.get('date', '')} | {p.get('runs', '')} |")
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------------------------------- main

def _load(name: str) -> PublishedTable | None:
    return load_published(name) if name in available_tables() else None


def _frame(sources):
    return collate.prepare_records(read_records(*sources))


def build_tables(sources, metric: str = "ate_rmse_kf_m", frame=None) -> list[Table]:
    """Every table, in README order, from the records of `sources` (a records folder, a .jsonl file or a folder
    of them, or a list of these; see records.raw_records), or from an already prepared `frame`."""
    if frame is None:
        frame = _frame([sources] if isinstance(sources, (str, Path)) else sources)
    tables = [
        ate_table(frame, "tum", _load("tum"), metric, "tum", "Tracking on TUM RGB-D dynamic sequences"),
        ate_table(frame, "bonn", _load("bonn"), metric, "bonn", "Tracking on Bonn RGB-D Dynamic"),
        ablation_table(frame, _load("ablation"), metric),
        speed_table(frame, _load("speed")),
        ate_table(frame, "synthetic", None, metric, "synthetic", "Tracking on synthetic dynamic sequences",
                  decimals=2),
        mask_iou_table(frame),
    ]
    if len(frame) and (frame["table_dataset"] == "shibuya").any():
        tables.insert(2, ate_table(frame, "shibuya", None, metric, "shibuya", "Tracking on AirDOS-Shibuya"))
    return tables


def _write_figures(frame, out: Path, metric: str) -> list[str]:
    """ATE bar charts per table dataset and the latest trajectory plot per sequence (from its run folder, where
    that folder is on this machine)."""
    from dy3dgs.report.plots import plot_ate_bars

    figures = []
    frame = _complete(frame)
    for dataset in ("tum", "bonn", "shibuya", "synthetic"):
        runs = frame[frame["table_dataset"] == dataset] if len(frame) else frame
        if len(runs) and metric in runs and runs[metric].notna().any():
            path = out / "figures" / f"ate_{dataset}.png"
            plot_ate_bars(runs, path, metric=metric, title=f"ATE per sequence and configuration ({dataset})")
            figures.append(str(path.relative_to(out)))
    ok = frame[frame["status"] == collate.OK] if len(frame) else frame
    if len(ok) and "run_dir" in ok:
        latest = ok.sort_values("recorded_at" if "recorded_at" in ok else "run_id").groupby("column").tail(1)
        for _, run in latest.iterrows():
            source = Path(str(run["run_dir"])) / "trajectory.png"
            if source.is_file():
                target = out / "figures" / f"trajectory_{run['sequence']}.png"
                write_bytes_atomic(target, source.read_bytes())
                figures.append(str(target.relative_to(out)))
    return figures


def display_source(source: str | Path) -> str:
    """A records source as the README names it: relative to the repository when it lies inside it."""
    try:
        return Path(source).resolve().relative_to(REPO).as_posix()
    except ValueError:
        return str(source)


def _sources_line(frame, sources) -> str:
    files = []
    for source in sources:
        path = Path(source)
        if path.is_dir():
            files += [display_source(f) for f in sorted(path.glob("*.jsonl"))]
            if (path / "runs").is_dir():
                files.append(f"{display_source(path)}/runs/")
        elif path.is_file():
            files.append(display_source(path))
    named = ", ".join(f"`{f}`" for f in files) or "none (`results/records/` holds no records yet)"
    return f"Records: {len(frame)} runs from {named}."


def _unknown_line(frame) -> list[str]:
    unknown = frame[frame["table_dataset"] == collate.UNKNOWN] if len(frame) else frame
    if not len(unknown):
        return []
    names = ", ".join(sorted(set(unknown["sequence"])))
    return [f"{len(unknown)} runs ({names}) are in no table: their records do not say whether the frames were a "
            "real recording or our generator's (`data_kind`), and the name is not a synth_* one; rerun them.", ""]


def readme(tables: list[Table], figures: list[str], frame, sources, peer_markdown: str,
           superseded: "collate.Superseded | None" = None) -> str:
    """results/README.md: how to read the tables, where the records are (and which superseded runs were left out),
    every table, the peer table."""
    lines = [
        "# Results",
        "",
        "Generated by `make tables` (`python -m dy3dgs.report.tables`) from the committed run records; do not edit "
        "by hand. Each table is also in this folder as `<name>.csv` (mean and std in separate columns, runs, "
        "generator seeds, ranks, provenance) and `<name>.tex` (booktabs). `make tables RECORDS=records` adds a "
        "local records folder; `make export-records RECORDS=records EXPERIMENT=<name>` commits its runs as "
        "`results/records/<name>.jsonl`, from which a fresh clone's `make tables` gives these files byte for byte.",
        "",
        _sources_line(frame, sources),
        "",
        *([superseded.line(), ""] if superseded is not None and superseded.runs else []),
        *_unknown_line(frame),
        "How to read a cell: mean ± sample standard deviation over the runs of one configuration (a row is one "
        "configuration: its records share a cell hash; configurations of one variant that never meet on a "
        "sequence, such as its runs on the handheld replays, share a row, and the provenance line names every "
        "commit behind it), with how many runs and whether they are *repeats* (the "
        "same data) or *seeds* (one run per generator seed, different data). `X`: tracking failure (every run of "
        "the cell failed, or its trajectory could not be evaluated); `(k/n X)`: k of the cell's n runs failed, the "
        "mean is over the others and the cell is not ranked; an Avg. over such a cell is no number; `-`: not "
        "available. Marks: best measured value per column **bold**, second <ins>underlined</ins>, third *italic*, "
        "ranked on the printed value among the measured cells without a failed run on the same generator seeds. "
        "Rows marked *(published)* are the seed paper's figures as printed (see `conf/published/`), measured on "
        "other data and hardware: shown, not ranked. Measured rows carry their provenance below each table; "
        "`+dirty` marks runs made from a checkout with uncommitted changes.",
        "",
    ]
    for table in tables:
        lines += [f"## {table.title}", "", *[f"- {note}" for note in table.notes], "", to_markdown(table)]
    lines += ["## Ours beside DSO (peers)", "", peer_markdown]
    if figures:
        lines += ["## Figures", ""] + [f"![{Path(f).stem}]({f})" for f in figures] + [""]
    return "\n".join(lines)


def make_tables(sources, out_dir: str | Path, metric: str = "ate_rmse_kf_m", figures: bool = False,
                all_configurations: bool = False) -> list[Path]:
    """Write every table (CSV, TeX), the peer table and README.md into `out_dir` from the records of `sources`
    (see build_tables); with `figures` also the PNGs (ATE bars, trajectories of the latest runs whose run folder
    is on this machine). Runs of superseded configurations are left out (collate.drop_superseded) unless
    `all_configurations`. The text files hold only what the records hold: the same records give the same bytes.
    Returns the files written."""
    from dy3dgs.report import peers

    sources = [sources] if isinstance(sources, (str, Path)) else list(sources)
    out = Path(out_dir)
    written: list[Path] = []
    for source in sources:
        if (Path(source) / "runs").is_dir():
            written.append(write_runs_csv(source))  # the flat view of a local folder's runs, beside them
    frame = _frame(sources)
    superseded = None
    if not all_configurations:
        frame, superseded = collate.drop_superseded(frame)
    tables = build_tables(sources, metric, frame=frame)
    for table in tables:
        written.append(write_text_atomic(out / f"{table.name}.csv", to_csv(table)))
        written.append(write_text_atomic(out / f"{table.name}.tex", to_latex(table)))
    other = "ate_rmse_m" if metric == "ate_rmse_kf_m" else None
    if other:
        for table in build_tables(sources, other, frame=frame):
            if table.name in ("tum", "bonn", "shibuya", "ablation", "synthetic"):
                written.append(write_text_atomic(out / f"{table.name}_allframes.csv", to_csv(table)))
                written.append(write_text_atomic(out / f"{table.name}_allframes.tex", to_latex(table)))
    peer_table = peers.build_peer_table(frame)
    written.append(write_text_atomic(out / "peers.csv", peers.to_csv(peer_table)))
    written.append(write_text_atomic(out / "peers.tex", peers.to_latex(peer_table)))
    figure_paths = _write_figures(frame, out, metric) if figures and len(frame) else []
    written += [out / f for f in figure_paths]
    text = readme(tables, figure_paths, frame, sources, peers.to_markdown(peer_table), superseded)
    written.append(write_text_atomic(out / "README.md", text))
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m dy3dgs.report.tables", description=__doc__.split("\n")[0])
    parser.add_argument("--records", nargs="*", default=None,
                        help="records sources: folders the runs wrote to, .jsonl files or folders of them "
                             "(default: results/records, the committed records)")
    parser.add_argument("--out", default="results", help="output folder (default ./results)")
    parser.add_argument("--metric", default="ate_rmse_kf_m", choices=("ate_rmse_kf_m", "ate_rmse_m"),
                        help="ATE field of the main tables (default: keyframes only, the paper's protocol)")
    parser.add_argument("--figures", action="store_true",
                        help="also draw the PNG figures (not byte-reproducible across machines; not committed)")
    parser.add_argument("--all-configurations", action="store_true",
                        help="keep the runs of superseded configurations (same variant and sequence, re-run later "
                             "from another commit) as columns of their own")
    args = parser.parse_args(argv)
    sources = args.records if args.records else [display_source(COMMITTED_RECORDS)]
    missing = [s for s in sources if not Path(s).exists()]
    if missing and args.records:
        print(f"error: records source {missing[0]} does not exist; pass a records folder (config `records_dir`) or "
              "a results/records/*.jsonl file", file=sys.stderr)
        return 2
    written = make_tables(sources, args.out, metric=args.metric, figures=args.figures,
                          all_configurations=args.all_configurations)
    print(f"wrote {len(written)} files to {args.out}/ from {', '.join(str(s) for s in sources)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
