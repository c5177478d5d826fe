"""The paper's published figures: every YAML loads, cites its source, has one value per column; spot checks
against the paper's tables; Bonn's printed averages agree with its rows (a check of the transcription)."""

from __future__ import annotations

import pytest

from dy3dgs.errors import ConfigError
from dy3dgs.report.published import available_tables, load_published


def test_every_published_table_loads_and_cites_a_source():
    assert set(available_tables()) >= {"tum", "bonn", "ablation", "speed"}
    for name in available_tables():
        table = load_published(name)
        assert table.source["url"].startswith("https://arxiv.org/abs/2506.05965")
        assert table.source["table"]
        for row in table.rows:
            assert set(row.values) == set(table.keys)


def test_spot_values_from_the_paper():
    tum = {r.method: r for r in load_published("tum").rows}
    assert tum["Dy3DGS-SLAM"].values["tum_fr3_walking_xyz"] == 5.8
    assert tum["Dy3DGS-SLAM"].avg == 4.7
    assert tum["NICE-SLAM"].values["tum_fr3_walking_halfsphere"] == "X"
    assert tum["ReFusion"].values["tum_fr3_sitting_rpy"] is None
    bonn = {r.method: r for r in load_published("bonn").rows}
    assert bonn["Dy3DGS-SLAM"].values["bonn_balloon2"] == 1.9
    ablation = {r.extra["mask"]: r.avg for r in load_published("ablation").rows}
    assert ablation == {"flow": 7.6, "depth": 94.8, "fused": 3.0}
    assert (ablation["flow"] - ablation["fused"]) / ablation["flow"] == pytest.approx(0.6052, abs=1e-4)  # §V-A
    speed = {r.method: r.values for r in load_published("speed").rows}
    assert speed["Dy3DGS-SLAM"]["tracking_fps"] == 17.0 and speed["DytanVO"]["mapping_ms_per_kf"] is None


# Printed averages that are not the mean of their printed row (kept as printed; see the YAML's comment).
BONN_AVG_AS_PRINTED = {"NICE-SLAM": (44.1, 50.07)}


def test_bonn_printed_averages_match_their_rows():
    for row in load_published("bonn").rows:
        numbers = [v for v in row.values.values() if isinstance(v, float)]
        assert len(numbers) == 6 and row.avg is not None, row.method  # every Bonn cell is printed in the paper
        mean = sum(numbers) / len(numbers)
        if row.method in BONN_AVG_AS_PRINTED:
            assert (row.avg, round(mean, 2)) == BONN_AVG_AS_PRINTED[row.method]
        else:
            assert mean == pytest.approx(row.avg, abs=0.07), row.method


def test_bonn_mv_box_cells_as_the_paper_prints_them():
    bonn = {r.method: r for r in load_published("bonn").rows}
    box1, box2 = "bonn_moving_nonobstructing_box", "bonn_moving_nonobstructing_box2"
    printed = {"NICE-SLAM": (21.2, 31.9, 44.1), "Co-SLAM": (38.3, 70.0, 46.3), "ESLAM": (12.4, 17.7, 31.4)}
    for method, cells in printed.items():
        assert (bonn[method].values[box1], bonn[method].values[box2], bonn[method].avg) == cells, method


def test_bad_published_yaml_is_one_clear_error(tmp_path):
    (tmp_path / "t.yaml").write_text(
        "table: t\nsource: {url: 'https://example.org'}\ncolumns: [{paper: a, sequence: s1}]\n"
        "rows: [{method: M, values: [1.0, 2.0]}]\n")
    with pytest.raises(ConfigError, match="2 values for 1 columns"):
        load_published("t", tmp_path)
    (tmp_path / "u.yaml").write_text("table: u\ncolumns: [{paper: a, sequence: s1}]\nrows: [{method: M, values: [1]}]\n")
    with pytest.raises(ConfigError, match="need a source with a url"):
        load_published("u", tmp_path)
    with pytest.raises(ConfigError, match="known: t, u"):
        load_published("absent", tmp_path)
