"""The peer table: ours beside DSO per scene and generator seed (median over repeats), frames tracked, the
mean ± spread over seeds, and an FPS ratio only from runs timed side by side."""

from __future__ import annotations

import io

import pandas as pd
import pytest

from dy3dgs.report import peers, tables
from dy3dgs.report.records import append_record, cell_identity, config_hash


def _run(d, method, seed, repeat, ate_cm, fps, status="ok", timing_group=None, tracked=300):
    cfg = {"method": {"name": method}, "seq": {"label": "synth_box", "frames": 300, "seed": seed}, "repeat": repeat}
    h = config_hash(cfg)
    row = {"run_id": h, "config_hash": h, "cell_hash": cell_identity({**cfg, "timing_group": timing_group}),
           "status": status, "sequence": "synth_box", "sequence_seed": seed, "repeat": repeat,
           "data_kind": "synthetic", "variant": {"method": "dy3dgs", "mask": "fused", "pose": "single_pass", "flow": "dis"}
           if method == "dy3dgs" else {"method": method, "mask": "none", "pose": method, "flow": "none"},
           "ate_rmse_m": None if ate_cm is None else ate_cm / 100, "ate_alignment": "sim3",
           "frames_in_sequence": 300, "tracking_fps": fps, "timing_group": timing_group}
    if method == "dso":
        row["frames_tracked"] = tracked
    else:  # an older record of ours: frames processed less frames lost
        row.update(frames=300, lost_frames=300 - tracked)
    append_record(d, row)


@pytest.fixture
def records_dir(tmp_path):
    d = tmp_path / "records"
    _run(d, "dy3dgs", 0, 0, 2.0, 30.0, timing_group="t1", tracked=299)
    _run(d, "dy3dgs", 1, 0, 4.0, 30.0)
    for repeat, ate in enumerate((0.5, 0.9, 5.0)):  # DSO's repeats differ: the median is 0.9
        _run(d, "dso", 0, repeat, ate, 20.0, timing_group="t1", tracked=290)
    for repeat, ate in enumerate((1.0, 1.2, 1.4)):
        _run(d, "dso", 1, repeat, ate, 25.0)
    return d


def _csv(table):
    return pd.read_csv(io.StringIO(peers.to_csv(table)), dtype=str, keep_default_na=False)


def test_peer_table_per_seed_median_and_spread_over_seeds(records_dir):
    table = peers.build_peer_table(tables._frame([records_dir]))
    assert table.methods == ["Ours (fused+single_pass)", "DSO"]
    frame = _csv(table).set_index(["seed", "method"])
    assert float(frame.loc[("0", "DSO"), "ate_cm"]) == pytest.approx(0.9)  # median of 0.5, 0.9, 5.0
    assert frame.loc[("0", "DSO"), "ate_printed"] == "0.90 ± 2.49 (3 repeats)"
    assert frame.loc[("0", "DSO"), "frames_tracked"] == "290" and frame.loc[("0", "DSO"), "frames_in_sequence"] == "300"
    assert frame.loc[("0", "Ours (fused+single_pass)"), "frames_tracked"] == "299"
    assert float(frame.loc[("mean", "DSO"), "ate_cm"]) == pytest.approx((0.9 + 1.2) / 2)
    assert float(frame.loc[("mean", "Ours (fused+single_pass)"), "ate_cm"]) == pytest.approx(3.0)
    assert frame.loc[("mean", "DSO"), "ate_printed"].endswith("(2 seeds)")
    # only seed 0 was timed side by side (timing group t1): ratio 30 / 20
    assert table.fps_ratios == ["Ours (fused+single_pass) / DSO: 1.50x (median over 1 scene-seed pairs, range "
                                "1.50-1.50; timing group(s) t1)"]
    markdown = peers.to_markdown(table)
    assert "| synth_box | mean over seeds |" in markdown and "alignment: sim3" in markdown


def test_a_failed_peer_run_counts_and_no_side_by_side_timing_is_said(tmp_path):
    d = tmp_path / "records"
    _run(d, "dy3dgs", 0, 0, 2.0, 30.0)
    _run(d, "dso", 0, 0, 1.0, 20.0)
    _run(d, "dso", 0, 1, None, 20.0, status="failed")
    _run(d, "dy3dgs", 1, 0, 3.0, 30.0)
    _run(d, "dso", 1, 0, 1.0, 20.0)
    table = peers.build_peer_table(tables._frame([d]))
    frame = _csv(table).set_index(["seed", "method"])
    assert frame.loc[("0", "DSO"), "ate_printed"] == "1.00 (2 repeats, 1/2 X)"
    assert frame.loc[("mean", "DSO"), "ate_cm"] == "X"  # a seed with a failed run: no mean over seeds
    assert "not measured side by side" in table.fps_ratios[0]


def test_no_peer_runs_say_what_fills_the_table(tmp_path):
    table = peers.build_peer_table(tables._frame([tmp_path]))
    assert "EXPERIMENT=peers" in peers.to_markdown(table)
    assert peers.to_csv(table).startswith("scene,seed,method")
    assert "no runs of both" in peers.to_latex(table)


def test_the_fps_ratio_pairs_only_runs_of_the_same_timing_group(tmp_path):
    """A peer cell can hold repeats from the sweep (other load, no group) and from two side-by-side scripts: the
    ratio takes ours against the peer's runs of ours' group only."""
    d = tmp_path / "records"
    _run(d, "dy3dgs", 0, 0, 2.0, 15.0, timing_group="new")
    _run(d, "dso", 0, 0, 1.0, 60.0)  # sweep repeat on a quiet machine
    _run(d, "dso", 0, 1, 1.0, 50.0, timing_group="old")
    _run(d, "dso", 0, 2, 1.0, 30.0, timing_group="new")
    table = peers.build_peer_table(tables._frame([d]))
    assert table.fps_ratios == ["Ours (fused+single_pass) / DSO: 0.50x (median over 1 scene-seed pairs, range "
                                "0.50-0.50; timing group(s) new)"]


def test_the_fps_ratio_takes_the_latest_timing_group_of_a_scene_and_seed(tmp_path):
    """Timed twice side by side (the tracker got faster, its configuration and results the same): only the later
    group counts, once."""
    d = tmp_path / "records"
    _run(d, "dy3dgs", 0, 0, 2.0, 10.0, timing_group="20261221T100000-dso")
    _run(d, "dso", 0, 0, 1.0, 20.0, timing_group="20261221T100000-dso")
    _run(d, "dy3dgs", 0, 1, 2.0, 15.0, timing_group="20261221T120000-dso")
    _run(d, "dso", 0, 1, 1.0, 20.0, timing_group="20261221T120000-dso")
    table = peers.build_peer_table(tables._frame([d]))
    assert table.fps_ratios == ["Ours (fused+single_pass) / DSO: 0.75x (median over 1 scene-seed pairs, range "
                                "0.75-0.75; timing group(s) 20261221T120000-dso)"]


def test_only_our_monocular_tracking_only_runs_stand_beside_the_peer(records_dir):
    """DSO is monocular and has no map: an RGB-D run of ours, or one that built a Gaussian map, is not in the table
    (results/rgbd_vs_mono.md and the mapping results hold those)."""
    for name, extra in (("rgbd", {"variant": {"method": "dy3dgs", "mask": "fused", "pose": "single_pass",
                                              "flow": "dis", "depth": "sensor"}, "variant_depth": "sensor"}),
                        ("mapped", {"gaussians": 48000, "loss": "uniform"})):
        cfg = {"method": {"name": "dy3dgs"}, "seq": {"label": "synth_box", "frames": 300, "seed": 0}, "x": name}
        h = config_hash(cfg)
        append_record(records_dir, {
            "run_id": h, "config_hash": h, "cell_hash": cell_identity(cfg), "status": "ok", "sequence": "synth_box",
            "sequence_seed": 0, "repeat": 0, "data_kind": "synthetic", "ate_rmse_m": 0.001, "ate_alignment": "se3",
            "frames_in_sequence": 300, "frames": 300, "lost_frames": 0, "tracking_fps": 30.0,
            "variant": {"method": "dy3dgs", "mask": "fused", "pose": "single_pass", "flow": "dis",
                        "loss": extra.pop("loss", "paper")}, **extra})
    table = peers.build_peer_table(tables._frame([records_dir]))
    assert table.methods == ["Ours (fused+single_pass)", "DSO"]
