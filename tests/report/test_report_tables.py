"""`make tables` on a small fake records folder: highlight marks in the right cells, X for failures, - for
missing, mean ± std for repeats, published rows beside measured ones, provenance columns."""

from __future__ import annotations

import io
import json

import pandas as pd
import pytest

from dy3dgs.report import tables
from dy3dgs.report.records import append_record, cell_identity, config_hash, export_records

VARIANT = {"pose": "single_pass", "flow": "dis", "depth": "map", "loss": "paper", "renderer": "cpu"}


def _record(records_dir, sequence, mask, repeat, ate_cm, status="ok", seed=None, frames=150, data_kind=None,
            extra_cfg=None, **extra):
    """One run record as the pipeline writes it: config hash (with repeat), cell hash (without repeat and
    seeds) from the run's config, data kind."""
    cfg = {"seq": {"label": sequence, "frames": frames, "seed": seed}, "mask": {"name": mask}, "repeat": repeat,
           **(extra_cfg or {})}
    h = config_hash(cfg)
    if data_kind is None:
        data_kind = "synthetic" if sequence.startswith("synth_") else "real"
    row = {
        "run_id": h, "config_hash": h, "cell_hash": cell_identity(cfg), "repeat": repeat, "status": status,
        "sequence": sequence, "sequence_seed": seed, "data_kind": data_kind,
        "variant": {"mask": mask, **VARIANT},
        "ate_rmse_m": None if ate_cm is None else ate_cm / 100 + 0.001,
        "ate_rmse_kf_m": None if ate_cm is None else ate_cm / 100,
        "tracking_fps": 12.0, "fps_end_to_end": 6.0, "mapping_ms_per_kf": 200.0, "network_update_ms": 3.0,
        "mem_peak_mb": 800.0, "cuda_mem_peak_mb": None, "mask_iou": 0.5,
        "provenance": {"git_commit": "c0ffee" + "0" * 34, "device": "cpu", "date": "2026-12-12T11:00:00+00:00"},
        **extra,
    }
    if data_kind == "legacy":  # a record written before the field existed
        del row["data_kind"]
    append_record(records_dir, row)


@pytest.fixture
def records_dir(tmp_path):
    """A records folder: synthetic walking/static x flow/depth/fused (two repeats), one failed cell, one
    partly failed cell, a TUM run that beats the paper, and runs that are not results (skipped, partial)."""
    d = tmp_path / "records"
    for repeat, (flow_walk, flow_static) in enumerate([(4.0, 2.0), (6.0, 2.0)]):
        _record(d, "synth_walking", "flow", repeat, flow_walk)
        _record(d, "synth_walking", "depth", repeat, 3.0)
        _record(d, "synth_walking", "fused", repeat, 1.0)
        _record(d, "synth_static", "flow", repeat, flow_static)
        _record(d, "synth_static", "depth", repeat, None, status="failed", error="tracking lost")
    _record(d, "synth_static", "fused", 0, 1.5)
    _record(d, "synth_static", "fused", 1, None, status="failed", error="tracking lost")
    _record(d, "rgbd_dataset_freiburg3_walking_xyz", "fused", 0, 1.0)  # folder name -> tum_fr3_walking_xyz
    _record(d, "rgbd_dataset_freiburg3_walking_xyz", "none", 0, 9.0)
    _record(d, "synth_walking", "none", 0, 0.1, status="skipped")
    _record(d, "synth_walking", "none", 1, 0.1, status="partial")
    return d


def _table(records_dir, name):
    return next(t for t in tables.build_tables(records_dir) if t.name == name)


def _csv(table):
    return pd.read_csv(io.StringIO(tables.to_csv(table)), dtype=str, keep_default_na=False).set_index("method")


def test_synthetic_table_marks_and_failures_in_csv(records_dir):
    frame = _csv(_table(records_dir, "synthetic"))
    flow, depth, fused = "Ours (flow+single_pass)", "Ours (depth+single_pass)", "Ours (fused+single_pass)"
    assert set(frame.index) == {flow, depth, fused}  # skipped/partial runs of mask=none are not results
    # walking: fused 1.0 first, depth 3.0 second, flow 5.0 (4 and 6) third
    assert frame.loc[fused, "synth_walking_rank"] == "1"
    assert frame.loc[depth, "synth_walking_rank"] == "2"
    assert frame.loc[flow, "synth_walking_rank"] == "3"
    assert float(frame.loc[flow, "synth_walking_mean"]) == pytest.approx(5.0)
    assert float(frame.loc[flow, "synth_walking_std"]) == pytest.approx(2 ** 0.5)
    assert frame.loc[flow, "synth_walking_n"] == "2"
    # static: depth failed on every run -> X, unranked
    assert frame.loc[depth, "synth_static_mean"] == "X"
    assert frame.loc[depth, "synth_static_failed"] == "2"
    assert frame.loc[depth, "synth_static_rank"] == ""
    # provenance columns on measured rows: one cell hash per sequence, both repeats behind each
    assert frame.loc[fused, "git_commit"].startswith("c0ffee")
    assert frame.loc[fused, "device"] == "cpu"
    assert len(frame.loc[fused, "cell_hash"].split(";")) == 2
    assert len(frame.loc[fused, "config_hash"].split(";")) == 4


def test_a_failed_run_counts_its_cell_is_not_ranked_and_its_average_is_no_number(records_dir):
    table = _table(records_dir, "synthetic")
    frame = _csv(table)
    fused, flow = "Ours (fused+single_pass)", "Ours (flow+single_pass)"
    # static: fused worked once of two: its mean (1.5) is the lowest printed, but it is not ranked
    assert float(frame.loc[fused, "synth_static_mean"]) == pytest.approx(1.5)
    assert frame.loc[fused, "synth_static_failed"] == "1"
    assert frame.loc[fused, "synth_static_rank"] == ""
    # ... and its Avg. over the two sequences is no number, never ranked
    assert frame.loc[fused, "avg_mean"] == "X" and frame.loc[fused, "avg_rank"] == ""
    assert float(frame.loc[flow, "avg_mean"]) == pytest.approx(3.5)
    main_table = tables.to_markdown(table).split("\n\n")[0]
    rows = {r.split(" | ")[0].strip("| "): r.split(" | ") for r in main_table.splitlines() if r.startswith("| Ours")}
    assert rows[fused][2] == "1.50 (2 repeats, 1/2 X)"
    assert rows[fused][3].strip(" |") == "(1/4 X)"
    assert rows["Ours (depth+single_pass)"][3].strip(" |") == "X"


def test_synthetic_table_latex_and_markdown_marks(records_dir):
    table = _table(records_dir, "synthetic")
    latex = tables.to_latex(table)
    assert r"\toprule" in latex and r"\midrule" in latex and r"\bottomrule" in latex
    line = {l.split(" & ")[0]: l for l in latex.splitlines() if l.startswith("Ours")}
    assert line["Ours (fused+single\\_pass)"].split(" & ")[1] == r"\textbf{1.00 $\pm$ 0.00 (2 repeats)}"
    assert line["Ours (depth+single\\_pass)"].split(" & ")[1] == r"\underline{3.00 $\pm$ 0.00 (2 repeats)}"
    assert line["Ours (flow+single\\_pass)"].split(" & ")[1] == r"\textit{5.00 $\pm$ 1.41 (2 repeats)}"
    assert line["Ours (depth+single\\_pass)"].split(" & ")[2] == "X"
    assert line["Ours (fused+single\\_pass)"].split(" & ")[2] == r"1.50 (2 repeats, 1/2 X)"

    main_table = tables.to_markdown(table).split("\n\n")[0]  # the provenance table follows a blank line
    rows = {r.split(" | ")[0].strip("| "): r.split(" | ") for r in main_table.splitlines() if r.startswith("| Ours")}
    assert rows["Ours (fused+single_pass)"][1] == "**1.00 ± 0.00 (2 repeats)**"
    assert rows["Ours (depth+single_pass)"][1] == "<ins>3.00 ± 0.00 (2 repeats)</ins>"
    assert rows["Ours (flow+single_pass)"][1] == "*5.00 ± 1.41 (2 repeats)*"


def test_cells_are_one_configuration(tmp_path):
    """A 60-frame run and a run with a typo'd extra key are other rows, not repeats of the 150-frame cell;
    generator seeds of one configuration are one cell, said to be seeds."""
    d = tmp_path / "records"
    _record(d, "synth_walking", "fused", 0, 2.0)
    _record(d, "synth_walking", "fused", 1, 4.0)
    _record(d, "synth_walking", "fused", 0, 9.0, frames=60)
    _record(d, "synth_walking", "fused", 0, 7.0, extra_cfg={"maks": "fused"})
    for seed, ate in enumerate((1.0, 2.0, 3.0)):
        _record(d, "synth_box", "flow", 0, ate, seed=seed)
    table = _table(d, "synthetic")
    frame = _csv(table)
    fused = [m for m in frame.index if m.startswith("Ours (fused")]
    assert len(fused) == 3 and all("[config " in m for m in fused)
    means = sorted(float(frame.loc[m, "synth_walking_mean"]) for m in fused)
    assert means == [pytest.approx(3.0), pytest.approx(7.0), pytest.approx(9.0)]
    assert sorted(frame.loc[m, "synth_walking_n"] for m in fused) == ["1", "1", "2"]
    assert frame.loc["Ours (flow+single_pass)", "synth_box_seeds"] == "0;1;2"
    markdown = tables.to_markdown(table)
    assert "2.00 ± 1.00 (3 seeds)" in markdown and "3.00 ± 1.41 (2 repeats)" in markdown
    assert "9.00 (1 run)" in markdown


def test_real_tables_take_real_data_only(tmp_path):
    d = tmp_path / "records"
    _record(d, "bonn_balloon2", "fused", 0, 2.0, data_kind="synthetic")  # a stand-in under a real name
    _record(d, "tum_fr3_walking_xyz", "fused", 0, 3.0, data_kind="legacy")  # no data_kind, not synth_*: unknown
    _record(d, "synth_box", "fused", 0, 4.0, data_kind="legacy")  # no data_kind, synth_*: synthetic
    _record(d, "bonn_balloon", "fused", 0, 5.0)  # data_kind real
    built = {t.name: t for t in tables.build_tables(d)}
    assert not [r for r in built["tum"].rows if not r.published]
    bonn = _csv(built["bonn"])
    ours = [m for m in bonn.index if m.startswith("Ours")]
    assert len(ours) == 1 and bonn.loc[ours[0], "bonn_balloon2_mean"] == "-"
    assert float(bonn.loc[ours[0], "bonn_balloon_mean"]) == pytest.approx(5.0)
    synthetic = built["synthetic"]
    headers = [c.header for c in synthetic.columns]
    assert headers == ["box", "bonn_balloon2 (synthetic stand-in)", "Avg."]
    assert any("synthetic stand-in" in note and "bonn_balloon2" in note for note in synthetic.notes)
    out = tmp_path / "results"
    tables.make_tables(d, out)
    readme = (out / "README.md").read_text()
    assert "1 runs (tum_fr3_walking_xyz) are in no table" in readme


def test_tum_table_shows_published_rows_and_ranks_only_measured_ones(records_dir):
    table = _table(records_dir, "tum")
    frame = _csv(table)
    ours, baseline = "Ours (fused+single_pass)", "Ours (none+single_pass)"
    assert frame.loc[ours, "kind"] == "measured"
    assert frame.loc["DynaSLAM", "kind"] == "published"
    assert "arxiv.org/abs/2506.05965" in frame.loc["DynaSLAM", "source"]
    # wk_xyz: ours 1.0 < DynaSLAM 1.7 < baseline 9.0: only the measured rows are ranked
    assert frame.loc[ours, "tum_fr3_walking_xyz_rank"] == "1"
    assert frame.loc[baseline, "tum_fr3_walking_xyz_rank"] == "2"
    assert set(frame.loc[frame["kind"] == "published"].filter(like="_rank").stack()) == {""}
    assert frame.loc["NICE-SLAM", "tum_fr3_walking_halfsphere_mean"] == "X"  # the paper's failure
    assert frame.loc["ReFusion", "tum_fr3_sitting_xyz_mean"] == "-"  # not reported
    assert frame.loc[ours, "tum_fr3_walking_halfsphere_mean"] == "-"  # not run
    assert frame.loc[ours, "avg_mean"] == "-"  # an Avg. over one of six sequences would mislead
    markdown = tables.to_markdown(table)
    assert "*Traditional SLAM methods (published)*" in markdown and "*Measured (this repository)*" in markdown
    assert "| f3/wk_xyz |" in markdown
    assert "**1.7**" not in markdown


def test_rows_on_other_generator_seeds_are_not_ranked_together(tmp_path):
    d = tmp_path / "records"
    for seed, ate in ((0, 1.0), (1, 2.0)):
        _record(d, "synth_box", "fused", 0, ate, seed=seed)
        _record(d, "synth_box", "flow", 0, ate + 1.0, seed=seed)
    _record(d, "synth_box", "none", 0, 0.5, seed=5)  # lowest, but on another sequence: not comparable
    frame = _csv(_table(d, "synthetic"))
    assert frame.loc["Ours (fused+single_pass)", "synth_box_rank"] == "1"
    assert frame.loc["Ours (flow+single_pass)", "synth_box_rank"] == "2"
    assert frame.loc["Ours (none+single_pass)", "synth_box_rank"] == ""


def test_ablation_rows_are_mask_strategies_with_the_paper_average(records_dir):
    frame = _csv(_table(records_dir, "ablation"))
    assert list(frame.index[-4:]) == ["Ours (none)", "Ours (flow)", "Ours (depth)", "Ours (fused)"]
    assert frame.loc["Optical flow + depth (fused)", "avg_mean"] == "3.0"
    assert frame.loc["Depth mask", "avg_mean"] == "94.8"
    assert frame.loc["Depth mask", "avg_rank"] == ""
    assert float(frame.loc["Ours (fused)", "synth_walking_mean"]) == pytest.approx(1.0)


def test_speed_table_keeps_the_paper_and_measured_devices_apart(records_dir):
    frame = _csv(_table(records_dir, "speed"))
    assert frame.loc["Dy3DGS-SLAM", "tracking_fps_mean"] == "17.0"
    assert frame.loc["Dy3DGS-SLAM", "tracking_fps_rank"] == ""  # published: shown, not ranked
    measured = [m for m in frame.index if m.startswith("Ours")]
    assert any(m.endswith("on synthetic [cpu]") for m in measured)
    row = frame.loc[next(m for m in measured if "fused" in m and "synthetic" in m)]
    assert float(row["mem_peak_mb_mean"]) == pytest.approx(800.0)
    assert row["cuda_mem_peak_mb_mean"] == "-"


def test_make_tables_writes_csv_tex_and_readme(records_dir, tmp_path):
    out = tmp_path / "results"
    written = tables.make_tables(records_dir, out)
    names = {p.name for p in written}
    for name in ("tum", "bonn", "ablation", "speed", "synthetic", "synthetic_mask_iou", "peers"):
        assert f"{name}.csv" in names and f"{name}.tex" in names
    assert "synthetic_allframes.csv" in names
    runs = pd.read_csv(records_dir / "runs.csv")
    assert len(runs) == 16 and set(runs["status"]) == {"ok", "failed", "skipped", "partial"}
    readme = (out / "README.md").read_text()
    assert "## Tracking on TUM RGB-D dynamic sequences" in readme
    assert "| Measured row | cell hash | git commit | device | date | runs |" in readme
    assert "## Ours beside DSO (peers)" in readme
    assert not list(out.glob(".*.tmp")) and not (out / "figures").exists()


def test_same_records_give_the_same_bytes_and_say_a_dirty_checkout(records_dir, tmp_path):
    exported = tmp_path / "committed" / "synthetic.jsonl"
    export_records(records_dir, exported)
    first, second = tmp_path / "a", tmp_path / "b"
    tables.make_tables(exported.parent, first)
    tables.make_tables([str(exported)], second)
    for path in sorted(first.iterdir()):
        if path.name != "README.md":  # the README names its source files
            assert path.read_bytes() == (second / path.name).read_bytes(), path.name
    clean = (first / "README.md").read_text()
    assert "c0ffee000000+dirty" not in clean and "uncommitted changes" in clean  # the legend explains the mark
    lines = exported.read_text().splitlines()
    dirty = [json.loads(line) for line in lines]
    dirty[0]["provenance"]["dirty"] = True
    exported.write_text("".join(json.dumps(r) + "\n" for r in dirty))
    tables.make_tables(exported.parent, first)
    assert "c0ffee000000+dirty" in (first / "README.md").read_text()
    assert "the commit alone does not reproduce them" in (first / "README.md").read_text()


def test_empty_records_still_give_the_published_tables(tmp_path):
    out = tmp_path / "results"
    (tmp_path / "none").mkdir()
    assert tables.main(["--records", str(tmp_path / "none"), "--out", str(out)]) == 0
    tum = pd.read_csv(out / "tum.csv")
    assert "Dy3DGS-SLAM" in set(tum["method"]) and set(tum["kind"]) == {"published"}
    assert "make ablation experiment=synthetic launcher=parallel" in (out / "synthetic.tex").read_text()
    assert "make ablation experiment=paper_tum" in (out / "README.md").read_text()
    assert tables.main(["--records", str(tmp_path / "absent"), "--out", str(out)]) == 2


def test_speed_rows_count_only_the_runs_of_their_newest_commit(tmp_path):
    """The same configuration timed before and after a code change that kept its results: its ATE pools both
    runs, its speed is the newer code's."""
    d = tmp_path / "records"
    _record(d, "synth_box", "fused", 0, 1.0, tracking_fps=10.0,
            provenance={"git_commit": "a" * 40, "device": "cpu", "date": "2026-12-12T11:00:00+00:00"})
    _record(d, "synth_box", "fused", 1, 3.0, tracking_fps=20.0,
            provenance={"git_commit": "b" * 40, "device": "cpu", "date": "2026-12-13T11:00:00+00:00"})
    speed = _csv(_table(d, "speed"))
    assert float(speed.loc["Ours (fused+single_pass) on synthetic [cpu]", "tracking_fps_mean"]) == pytest.approx(20.0)
    assert speed.loc["Ours (fused+single_pass) on synthetic [cpu]", "tracking_fps_n"] == "1"
    ate = _csv(_table(d, "synthetic"))
    assert float(ate.loc["Ours (fused+single_pass)", "synth_box_mean"]) == pytest.approx(2.0)


def test_speed_rows_on_other_devices_are_not_ranked_together(tmp_path):
    d = tmp_path / "records"
    _record(d, "synth_box", "fused", 0, 1.0, tracking_fps=10.0)
    _record(d, "synth_box", "flow", 0, 1.0, tracking_fps=20.0)
    _record(d, "synth_box", "none", 0, 1.0, tracking_fps=90.0,
            provenance={"git_commit": "c" * 40, "device": "NVIDIA H100", "date": "2026-12-12T11:00:00+00:00"})
    frame = _csv(_table(d, "speed"))
    assert frame.loc["Ours (flow+single_pass) on synthetic [cpu]", "tracking_fps_rank"] == "1"
    assert frame.loc["Ours (fused+single_pass) on synthetic [cpu]", "tracking_fps_rank"] == "2"
    assert frame.loc["Ours (none+single_pass) on synthetic [NVIDIA H100]", "tracking_fps_rank"] == ""
    assert frame.loc["Ours (flow+single_pass) on synthetic [cpu]", "tracking_fps_seeds"] == "-"
