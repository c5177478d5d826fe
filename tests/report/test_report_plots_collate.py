"""Figures are written (valid PNGs, atomically) and the record collation names sequences and rows right."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from dy3dgs.geometry import se3_exp
from dy3dgs.report import collate
from dy3dgs.report.plots import mask_strip, overlay_mask, plot_ate_bars, plot_trajectory
from dy3dgs.types import Trajectory

PNG = b"\x89PNG\r\n\x1a\n"


def _trajectory(n=40, seed=0):
    rng = np.random.default_rng(seed)
    poses = [np.eye(4)]
    for _ in range(n - 1):
        poses.append(poses[-1] @ se3_exp(np.concatenate([rng.normal(0, 0.05, 3), rng.normal(0, 0.02, 3)])))
    return Trajectory(np.arange(n) / 10.0, np.stack(poses))


def test_trajectory_plot_is_a_png(tmp_path):
    gt = _trajectory()
    est = Trajectory(gt.timestamps, gt.poses.copy())
    est.poses[:, :3, 3] *= 0.5  # monocular scale
    path = plot_trajectory(gt, est, tmp_path / "figs" / "trajectory.png", align="sim3")
    assert path.read_bytes()[:8] == PNG
    assert [p.name for p in path.parent.iterdir()] == ["trajectory.png"]


def test_ate_bars_and_mask_strip_are_pngs(tmp_path):
    records = pd.DataFrame([
        {"sequence": "synth_walking", "status": "ok", "variant.mask": m, "variant.pose": "iterative",
         "ate_rmse_kf_m": a, "run_id": f"{m}{i}", "cell_hash": f"{m}000000000-00000000"}
        for i, (m, a) in enumerate([("flow", 0.05), ("fused", 0.02), ("fused", 0.03)])
    ] + [{"sequence": "synth_static", "status": "failed", "variant.mask": "flow", "variant.pose": "iterative",
          "ate_rmse_kf_m": None, "run_id": "x", "cell_hash": "flow000000000-11111111"}])
    assert plot_ate_bars(records, tmp_path / "bars.png").read_bytes()[:8] == PNG
    rgb = np.full((24, 32, 3), 100, np.uint8)
    mask = np.zeros((24, 32), bool)
    mask[:12] = True
    strip = mask_strip([rgb, rgb], {"flow": [mask, ~mask], "fused": [mask, mask]}, tmp_path / "strip.png")
    assert strip.read_bytes()[:8] == PNG
    with pytest.raises(ValueError, match="1 masks for 2 frames"):
        mask_strip([rgb, rgb], {"flow": [mask]}, tmp_path / "bad.png")


def test_overlay_tints_only_masked_pixels():
    rgb = np.full((4, 4, 3), 100, np.uint8)
    mask = np.zeros((4, 4), bool)
    mask[0, 0] = True
    out = overlay_mask(rgb, mask, alpha=0.5)
    assert tuple(out[0, 0]) == (178, 70, 70)
    assert (out[1:] == 100).all()


@pytest.mark.parametrize("name,expected", [
    ("rgbd_dataset_freiburg3_walking_xyz", "tum_fr3_walking_xyz"),
    ("/data/rgbd_bonn_balloon2/", "bonn_balloon2"),
    ("RoadCrossing03", "shibuya_roadcrossing03"),
    ("synth_walking", "synth_walking"),
    ("bonn_crowd", "bonn_crowd"),
])
def test_canonical_sequence_names(name, expected):
    assert collate.canonical_sequence(name) == expected


def _runs(*rows):
    return collate.prepare_records(pd.DataFrame([{"status": "ok", "sequence": "synth_walking", **r} for r in rows]))


def test_row_labels_name_the_axes_that_vary():
    work = collate.assign_rows(_runs(
        {"run_id": "a", "cell_hash": "aaaaaaaaaaaa-00000000", "variant_mask": "fused", "variant_pose": "iterative",
         "variant_depth": "map"},
        {"run_id": "b", "cell_hash": "bbbbbbbbbbbb-00000000", "variant_mask": "fused", "variant_pose": "iterative",
         "variant_depth": "sensor"},
        {"run_id": "c", "cell_hash": "cccccccccccc-00000000", "variant_mask": "flow", "variant_pose": "iterative",
         "variant_depth": "map", "row_label": "My label"},
        {"run_id": "d", "cell_hash": "dddddddddddd-00000000", "variant_method": "dso"},
    ))
    assert list(work["_label"]) == [
        "Ours (fused+iterative, depth=map)", "Ours (fused+iterative, depth=sensor)", "My label", "DSO"]
    assert list(work["dataset"]) == ["synthetic"] * 4
    assert list(work["variant_method"]) == ["dy3dgs", "dy3dgs", "dy3dgs", "dso"]  # old records: ours


def test_one_row_per_configuration_and_a_label_that_tells_them_apart():
    work = collate.assign_rows(_runs(
        {"run_id": "a", "cell_hash": "aaaaaaaaaaaa-00000000", "variant_mask": "fused"},
        {"run_id": "b", "cell_hash": "aaaaaaaaaaaa-00000000", "variant_mask": "fused", "repeat": 1},
        {"run_id": "c", "cell_hash": "aaaaaaaaaaaa-11111111", "variant_mask": "fused", "sequence": "synth_box"},
        {"run_id": "d", "cell_hash": "bbbbbbbbbbbb-00000000", "variant_mask": "fused"},  # e.g. 60 frames
        {"run_id": "e", "variant_mask": "fused"},  # no cell hash: nothing shows it shares a configuration
    ))
    assert work["_row"].nunique() == 3
    assert list(work["_label"][:3]) == ["Ours (fused+?) [config aaaaaaaa]"] * 3
    assert work["_label"].iloc[3] == "Ours (fused+?) [config bbbbbbbb]"
    assert work["_label"].iloc[4] == "Ours (fused+?) [config e]"


def test_data_kind_decides_the_table_never_the_name():
    frame = _runs({"sequence": "bonn_balloon2", "data_kind": "synthetic"},
                  {"sequence": "bonn_balloon2", "data_kind": "real"},
                  {"sequence": "bonn_balloon2"},
                  {"sequence": "synth_box"})
    assert list(frame["table_dataset"]) == ["synthetic", "bonn", "unknown", "synthetic"]
    assert list(frame["column"]) == ["bonn_balloon2 (synthetic stand-in)", "bonn_balloon2", "bonn_balloon2",
                                     "synth_box"]


def test_aggregate_leaves_out_missing_figures():
    cell = collate.aggregate([1.0, 3.0, None, float("nan")], failed=1, seeds=[0, 1, None, float("nan")],
                             measured=True)
    assert (cell.mean, cell.n, cell.failed, cell.seeds) == (2.0, 2, 1, (0, 1, None))
    assert cell.std == pytest.approx(2 ** 0.5)
    assert not cell.rankable  # a cell with a failed run is never ranked
    assert collate.aggregate([], failed=2).is_failure
    assert collate.aggregate([None]).is_missing
    assert collate.aggregate([1.0, 2.0, 9.0], median=True).mean == 2.0


@pytest.mark.parametrize("runs,seeds,note", [
    (1, [None], "1 run"), (3, [None] * 3, "3 repeats"), (3, [0, 1, 2], "3 seeds"), (4, [0, 0, 1, 1], "4 runs over 2 seeds"),
])
def test_a_cell_says_whether_its_runs_are_repeats_or_seeds(runs, seeds, note):
    assert collate.aggregate([1.0] * runs, seeds=seeds, measured=True).runs_note() == note


def test_unevaluable_ok_run_counts_as_failure():
    work = collate.assign_rows(_runs(
        {"run_id": "a", "cell_hash": "aaaaaaaaaaaa-0", "variant_mask": "fused", "ate_rmse_m": None,
         "evaluation_error": "no matching timestamps"},
        {"run_id": "b", "cell_hash": "aaaaaaaaaaaa-1", "sequence": "synth_box", "variant_mask": "fused",
         "ate_rmse_m": None},
    ))
    cells = collate.cells_by_row(work, "column", "ate_rmse_m")
    assert cells[("aaaaaaaaaaaa", "synth_walking")].is_failure
    assert cells[("aaaaaaaaaaaa", "synth_box")].is_missing


def test_a_run_that_posed_fewer_than_three_frames_is_a_failure_not_a_blank():
    """DSO lost at the start of a sequence posed 2 of 150 frames: no alignment, so no ATE. It is a failure ('X'),
    as the pipeline now records it; an older record without the error still counts as one."""
    from dy3dgs.pipeline import _trajectory_metrics
    from dy3dgs.types import Trajectory

    gt = Trajectory(np.arange(10.0), np.tile(np.eye(4), (10, 1, 1)))
    metrics = _trajectory_metrics(gt, Trajectory(np.arange(2.0), np.tile(np.eye(4), (2, 1, 1))), [], True)
    assert metrics["ate_rmse_m"] is None and "2 frames" in metrics["evaluation_error"]
    work = collate.assign_rows(_runs(
        {"run_id": "a", "cell_hash": "aaaaaaaaaaaa-0", "variant_mask": "fused", "ate_rmse_m": None,
         "frames_tracked": 2},
    ))
    assert collate.cells_by_row(work, "column", "ate_rmse_m")[("aaaaaaaaaaaa", "synth_walking")].is_failure


def test_provenance_marks_dirty_checkouts():
    frame = pd.DataFrame({"config_hash": ["a", "b"], "provenance.git_commit": ["c" * 40, "c" * 40],
                          "provenance.dirty": [True, False], "provenance.device": ["cpu", "cpu"],
                          "provenance.date": ["2026-01-02", "2026-01-01"]})
    info = collate.provenance_of(frame)
    assert info["git_commit"] == f"{'c' * 40};{'c' * 40}+dirty"
    assert info["date"] == "2026-01-01..2026-01-02" and info["runs"] == "2" and info["config_hash"] == "a;b"
