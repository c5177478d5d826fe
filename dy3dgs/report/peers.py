"""The peer table: our tracker beside a classic peer (DSO) on the same sequences and generator seeds.

Per scene and generator seed, for each configuration of ours and of the peer: ATE RMSE over all tracked frames
(cm, `ate_rmse_m`, Sim(3) for monocular runs), as the median over the configuration's repeats (DSO is not
deterministic; ours uses the same median so the two compare like for like), and frames tracked / in the
sequence; per scene the mean ± sample std of those medians over the seeds. The tracking-FPS ratio ours / peer
comes only from runs that share a `timing_group` (measured one after the other in one script); elsewhere the
table says the speeds were not measured side by side. Only scenes on which both ours and a peer ran are listed.
The peer is monocular odometry without a map, so only our runs on that footing take part: no sensor depth
(`results/rgbd_vs_mono.md` compares those with ours monocular) and no Gaussian map (a mapped run's trajectory is
the same, its speed is not).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dy3dgs.report import collate
from dy3dgs.report.collate import Cell

METRIC = "ate_rmse_m"
DECIMALS = 2


@dataclass
class PeerCell:
    """One configuration on one scene and seed (or over all seeds of a scene): ATE cell in cm, frames with a
    pose and frames in the sequence (medians over the runs that did not fail; summed over seeds in a summary),
    the median tracking FPS with the timing group of the runs (None when they do not share one), and the median
    tracking FPS of the runs of each timing group (a cell can hold repeats from a sweep and from side-by-side
    scripts; an FPS ratio may only pair runs timed together)."""

    ate: Cell
    tracked: int | None = None
    in_sequence: int | None = None
    fps: float | None = None
    timing_group: str | None = None
    fps_by_group: dict[str, float] = field(default_factory=dict)


@dataclass
class PeerTable:
    methods: list[str]  # row labels of the configurations, ours first
    ours: set[str]
    scenes: list[str]
    seeds: dict[str, list]  # scene -> generator seeds (None: a recording)
    cells: dict[tuple[str, object, str], PeerCell]  # (scene, seed, method) -> cell
    summary: dict[tuple[str, str], PeerCell]  # (scene, method) -> over the seeds
    fps_ratios: list[str] = field(default_factory=list)
    alignments: list[str] = field(default_factory=list)
    provenance: str = ""


def _tracked(run) -> float | None:
    value = run.get("frames_tracked")
    if value is not None and value == value:
        return float(value)
    frames, lost = run.get("frames"), run.get("lost_frames")
    if frames is None or frames != frames:
        return None
    return float(frames) - (float(lost) if lost is not None and lost == lost else 0.0)


def _median_int(values) -> int | None:
    clean = [float(v) for v in values if v is not None and v == v]
    return int(round(float(np.median(clean)))) if clean else None


def _seed_cell(group) -> PeerCell:
    ok = group[group["status"] == collate.OK]
    values, failed = [], int((group["status"] == collate.FAILED).sum())
    for _, run in ok.iterrows():
        value = run.get(METRIC)
        if (value is None or value != value) and collate.is_unevaluable(run):
            failed += 1
        values.append(None if value is None or value != value else 100.0 * float(value))
    ate = collate.aggregate(values, failed=failed, seeds=group["seed_key"], measured=True, median=True)
    fps = [v for v in ok.get("tracking_fps", []) if v is not None and v == v]
    groups = {g for g in ok.get("timing_group", []) if isinstance(g, str) and g}
    by_group: dict[str, list[float]] = {}
    for _, run in ok.iterrows():
        group_id, value = run.get("timing_group"), run.get("tracking_fps")
        if isinstance(group_id, str) and group_id and value is not None and value == value:
            by_group.setdefault(group_id, []).append(float(value))
    return PeerCell(ate=ate, tracked=_median_int(_tracked(r) for _, r in ok.iterrows()),
                    in_sequence=_median_int(ok.get("frames_in_sequence", [])),
                    fps=float(np.median(fps)) if fps else None,
                    timing_group=groups.pop() if len(groups) == 1 else None,
                    fps_by_group={g: float(np.median(v)) for g, v in by_group.items()})


def _summary(cells: list[PeerCell], seeds: list) -> PeerCell:
    """Over the seeds of a scene: mean ± std of the per-seed medians; no number when a seed had a failed run or
    no figure."""
    if any(c.ate.failed for c in cells) or any(c.ate.mean is None for c in cells):
        ate = Cell(n=sum(c.ate.n for c in cells), failed=sum(c.ate.failed for c in cells), seeds=tuple(seeds),
                   measured=True, is_average=True)
        if ate.n == 0 and ate.failed == 0:
            ate = Cell()
    else:
        ate = collate.aggregate([c.ate.mean for c in cells], seeds=seeds, measured=True)
    both = [c for c in cells if c.tracked is not None and c.in_sequence is not None]
    return PeerCell(ate=ate, tracked=sum(c.tracked for c in both) if both else None,
                    in_sequence=sum(c.in_sequence for c in both) if both else None)


def _fps_ratios(table: PeerTable) -> list[str]:
    """'<ours> / <peer>: 1.23x (median over 5 scene-seed pairs, timing group(s) g)' per pair of configurations that
    were timed side by side on some scene and seed. Each scene and seed counts once, with its latest timing group
    (group ids begin with the time the script started): a configuration keeps its cell identity across code
    changes that leave its results alone (a faster tracker), so an earlier group timed older code."""
    lines = []
    for mine in [m for m in table.methods if m in table.ours]:
        for peer in [m for m in table.methods if m not in table.ours]:
            ratios, groups = [], set()
            for (scene, seed, method), cell in table.cells.items():
                other = table.cells.get((scene, seed, peer))
                if method != mine or other is None:
                    continue
                shared = [g for g in set(cell.fps_by_group) & set(other.fps_by_group) if other.fps_by_group[g] > 0]
                if shared:
                    group_id = max(shared)
                    ratios.append(cell.fps_by_group[group_id] / other.fps_by_group[group_id])
                    groups.add(group_id)
            if ratios:
                lines.append(f"{mine} / {peer}: {float(np.median(ratios)):.2f}x (median over {len(ratios)} "
                             f"scene-seed pairs, range {min(ratios):.2f}-{max(ratios):.2f}; timing group(s) "
                             f"{', '.join(sorted(groups))})")
            else:
                lines.append(f"{mine} / {peer}: not measured side by side (no scene and seed where both runs "
                             "share a `timing_group`)")
    return lines


def _same_footing_as_peers(run) -> bool:
    """A peer's run, or one of ours that is monocular and tracking only (no `depth=sensor`, no Gaussian map)."""
    if run.get("variant_method") != collate.OURS:
        return True
    gaussians = run.get("gaussians")
    mapped = gaussians is not None and gaussians == gaussians  # not None, not NaN
    return run.get("variant_depth") != "sensor" and not mapped


def build_peer_table(frame) -> PeerTable:
    """The peer table from a prepare_records() frame (complete runs on data of known kind)."""
    runs = frame[frame["status"].isin([collate.OK, collate.FAILED]) & (frame["table_dataset"] != collate.UNKNOWN)] \
        if len(frame) else frame
    empty = PeerTable(methods=[], ours=set(), scenes=[], seeds={}, cells={}, summary={})
    if not len(runs):
        return empty
    runs = runs[[_same_footing_as_peers(run) for _, run in runs.iterrows()]]
    peer_scenes = set(runs.loc[runs["variant_method"] != collate.OURS, "column"])
    our_scenes = set(runs.loc[runs["variant_method"] == collate.OURS, "column"])
    scenes = sorted(peer_scenes & our_scenes, key=collate.sequence_sort_key)
    runs = runs[runs["column"].isin(scenes)]
    if not len(runs):
        return empty
    work = collate.assign_rows(runs)
    ours = set(work.loc[work["variant_method"] == collate.OURS, "_label"])
    methods = sorted(ours) + sorted(set(work["_label"]) - ours)
    table = PeerTable(methods=methods, ours=ours, scenes=scenes, seeds={}, cells={}, summary={})
    for scene in scenes:
        scene_runs = work[work["column"] == scene]
        seeds = sorted(set(scene_runs["seed_key"]), key=lambda s: (s is None, s if s is not None else 0))
        table.seeds[scene] = seeds
        for method in methods:
            per_seed = []
            for seed in seeds:
                group = scene_runs[(scene_runs["_label"] == method)
                                   & scene_runs["seed_key"].map(lambda s, seed=seed: s == seed)]
                if len(group):
                    table.cells[(scene, seed, method)] = _seed_cell(group)
                    per_seed.append(table.cells[(scene, seed, method)])
            if per_seed:
                # a configuration missing on some seed of the scene has no mean over the scene's seeds
                table.summary[(scene, method)] = _summary(per_seed, seeds) if len(per_seed) == len(seeds) \
                    else PeerCell(ate=Cell())
    table.fps_ratios = _fps_ratios(table)
    table.alignments = sorted({str(a) for a in work.get("ate_alignment", []) if isinstance(a, str)})
    from dy3dgs.report.tables import provenance_line

    table.provenance = provenance_line(work)
    return table


# --------------------------------------------------------------------------------------------------- rendering

def _seed_text(seed) -> str:
    return "-" if seed is None else str(seed)


def _frames_text(cell: PeerCell | None) -> str:
    if cell is None or cell.tracked is None or cell.in_sequence is None:
        return "-"
    return f"{cell.tracked}/{cell.in_sequence}"


def _lines(table: PeerTable):
    """(scene, seed label, {method: PeerCell | None}) per table line: each seed, then the scene's summary."""
    for scene in table.scenes:
        for seed in table.seeds[scene]:
            yield scene, _seed_text(seed), {m: table.cells.get((scene, seed, m)) for m in table.methods}
        if len(table.seeds[scene]) > 1:
            yield scene, "mean over seeds", {m: table.summary.get((scene, m)) for m in table.methods}


def _notes(table: PeerTable) -> list[str]:
    align = ", ".join(table.alignments) or "none recorded"
    notes = [f"ATE RMSE in cm over all tracked frames (field `{METRIC}`, alignment: {align}); per scene and "
             "generator seed the median over a configuration's repeats, then the mean ± sample std of those "
             "medians over the scene's seeds. Tracked: frames with a pose / frames in the sequence (medians over "
             "repeats; summed over seeds). Rows are shown, not ranked."]
    notes += [f"Tracking-FPS ratio {line}." for line in table.fps_ratios]
    return notes


def to_markdown(table: PeerTable) -> str:
    from dy3dgs.report.tables import format_cell

    if not table.methods:
        return ("no scene has runs of both dy3dgs and a peer in the records yet; `DY3DGS_RECORDS=records/peers make "
                "ablation experiment=peers` (with DSO's repeats, see conf/experiment/peers.yaml), then `make "
                "export-records RECORDS=records/peers EXPERIMENT=peers` and `make tables` fill it.\n")
    header = ["Scene", "Seed"] + [f"{m} {what}" for m in table.methods for what in ("ATE (cm)", "tracked")]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for scene, seed, cells in _lines(table):
        values = []
        for method in table.methods:
            cell = cells[method]
            values += [format_cell(cell.ate if cell else None, DECIMALS), _frames_text(cell)]
        lines.append(f"| {scene} | {seed} | " + " | ".join(values) + " |")
    lines += ["", *[f"- {note}" for note in _notes(table)]]
    if table.provenance:
        lines += ["", f"Measured: {table.provenance}."]
    return "\n".join(lines) + "\n"


def to_csv(table: PeerTable) -> str:
    """One line per scene, seed ('mean' for the summary over seeds) and configuration: ATE (cm, 'X' failure or no
    number, '-' missing), its std, runs ok and failed, generator seeds, frames tracked and in the sequence,
    median tracking FPS and the timing group it was measured in."""
    import pandas as pd

    from dy3dgs.report.tables import format_cell

    rows = []
    for scene, seed, cells in _lines(table):
        for method, cell in cells.items():
            if cell is None:
                continue
            ate = cell.ate
            rows.append({
                "scene": scene, "seed": "mean" if seed == "mean over seeds" else seed, "method": method,
                "kind": "ours" if method in table.ours else "peer",
                "ate_cm": "-" if ate.is_missing else ("X" if ate.mean is None else round(ate.mean, 6)),
                "ate_std_cm": "" if ate.std is None else round(ate.std, 6),
                "ate_printed": format_cell(ate, DECIMALS),
                "runs_ok": ate.n, "runs_failed": ate.failed,
                "frames_tracked": "" if cell.tracked is None else cell.tracked,
                "frames_in_sequence": "" if cell.in_sequence is None else cell.in_sequence,
                "tracking_fps": "" if cell.fps is None else round(cell.fps, 6),
                "timing_group": cell.timing_group or "",
            })
    if not rows:
        return "scene,seed,method,kind,ate_cm,ate_std_cm,ate_printed,runs_ok,runs_failed,frames_tracked," \
               "frames_in_sequence,tracking_fps,timing_group\n"
    return pd.DataFrame(rows).to_csv(index=False, lineterminator="\n")


def to_latex(table: PeerTable) -> str:
    from dy3dgs.report.tables import format_cell, latex_escape

    width = 2 + 2 * len(table.methods)
    lines = [r"\begin{table}[t]", r"\centering",
             r"\caption{Ours beside the peer: ATE RMSE [cm] over all tracked frames (median over repeats; mean "
             r"$\pm$ std over generator seeds) and frames tracked / in the sequence. X: tracking failure.}",
             r"\label{tab:peers}", r"\begin{tabular}{ll" + "cc" * len(table.methods) + "}", r"\toprule"]
    if not table.methods:
        lines.append(rf"\multicolumn{{{width}}}{{l}}{{no runs of both dy3dgs and a peer recorded yet}} \\")
    else:
        lines.append("Scene & Seed & " + " & ".join(
            rf"\multicolumn{{2}}{{c}}{{{latex_escape(m)}}}" for m in table.methods) + r" \\")
        lines.append(" & & " + " & ".join("ATE & tracked" for _ in table.methods) + r" \\")
        lines.append(r"\midrule")
        for scene, seed, cells in _lines(table):
            values = []
            for method in table.methods:
                cell = cells[method]
                text = latex_escape(format_cell(cell.ate if cell else None, DECIMALS, pm="\x00"))
                values += [text.replace("\x00", r"$\pm$"), latex_escape(_frames_text(cell))]
            lines.append(f"{latex_escape(scene)} & {latex_escape(seed)} & " + " & ".join(values) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}", r"\end{table}"]
    lines += [f"% {latex_escape(note)}" for note in table.fps_ratios]
    if table.provenance:
        lines.append(f"% measured: {table.provenance}")
    return "\n".join(lines) + "\n"
