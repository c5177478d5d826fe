"""Run records: atomic writes, one record per run id, collation and dedupe, completeness, hashing, provenance."""

from __future__ import annotations

import json
import threading

import numpy as np
import pytest

from dy3dgs.report import records
from dy3dgs.report.records import (
    RecordError,
    append_record,
    config_hash,
    is_complete,
    make_run_id,
    provenance,
    read_records,
    write_json_atomic,
    write_runs_csv,
    write_text_atomic,
)


def test_interrupted_write_leaves_no_partial_file(tmp_path, monkeypatch):
    target = tmp_path / "metrics.json"
    write_json_atomic(target, {"ate_rmse_m": 0.1})

    real_fsync = records.os.fsync

    def crash_midway(fd):  # data is in the temp file, the process dies before the rename
        real_fsync(fd)
        raise KeyboardInterrupt

    monkeypatch.setattr(records.os, "fsync", crash_midway)
    with pytest.raises(KeyboardInterrupt):
        write_json_atomic(target, {"ate_rmse_m": 0.2, "big": list(range(10000))})
    monkeypatch.undo()
    assert json.loads(target.read_text()) == {"ate_rmse_m": 0.1}
    assert [p.name for p in tmp_path.iterdir()] == ["metrics.json"]

    with pytest.raises(KeyboardInterrupt):
        monkeypatch.setattr(records.os, "replace", lambda *a: (_ for _ in ()).throw(KeyboardInterrupt()))
        write_text_atomic(tmp_path / "new.txt", "half")
    assert [p.name for p in tmp_path.iterdir()] == ["metrics.json"]


def test_json_is_strict_with_nan_and_numpy(tmp_path):
    path = write_json_atomic(tmp_path / "m.json", {"a": float("nan"), "b": np.float32(1.5), "c": np.arange(3)})
    assert json.loads(path.read_text()) == {"a": None, "b": 1.5, "c": [0, 1, 2]}


def _row(sequence="synth_walking", mask="fused", repeat=0, ate=0.05, status="ok", **extra):
    cfg = {"seq": {"name": sequence}, "mask": {"name": mask}, "repeat": repeat}
    h = config_hash(cfg)
    return {"config_hash": h, "repeat": repeat, "status": status, "sequence": sequence,
            "variant": {"mask": mask, "pose": "iterative"}, "ate_rmse_m": ate,
            "provenance": {"git_commit": "abc", "device": "cpu"}, **extra}


def test_records_collate_flatten_and_dedupe(tmp_path):
    append_record(tmp_path, _row(mask="flow", ate=0.09))
    append_record(tmp_path, _row(mask="fused", ate=0.07))
    append_record(tmp_path, _row(mask="fused", ate=0.05))          # same cell, same repeat: replaces
    append_record(tmp_path, _row(mask="fused", repeat=1, ate=0.06))  # a second repeat: its own row
    (tmp_path / "runs" / ".half.json.tmp").write_text('{"run_id": "x", "ate')  # a writer still at work
    frame = read_records(tmp_path)
    assert len(frame) == 3
    assert {"variant.mask", "provenance.git_commit", "run_id"} <= set(frame.columns)
    fused = frame[(frame["variant.mask"] == "fused")].sort_values("repeat")
    assert list(fused["ate_rmse_m"]) == [0.05, 0.06]
    assert fused["run_id"].iloc[1].endswith("-r1")
    csv = write_runs_csv(tmp_path)
    assert len(csv.read_text().strip().splitlines()) == 4


def test_unreadable_record_is_skipped_with_warning(tmp_path):
    append_record(tmp_path, _row())
    (tmp_path / "runs" / "broken.json").write_text("{not json")
    with pytest.warns(UserWarning, match="broken.json"):
        frame = read_records(tmp_path)
    assert len(frame) == 1
    assert read_records(tmp_path / "absent").empty


def test_concurrent_writers_never_leave_half_rows(tmp_path):
    def writer(k):
        for i in range(20):
            append_record(tmp_path, _row(mask=f"m{i % 5}", ate=float(k), payload=list(range(2000))))

    threads = [threading.Thread(target=writer, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    frame = read_records(tmp_path)
    assert len(frame) == 5
    assert not list((tmp_path / "runs").glob(".*"))


def test_completeness_marks_a_sweep_cell_done(tmp_path):
    ok, failed, running = _row(mask="a"), _row(mask="b", status="failed", error="lost"), _row(mask="c", status="running")
    for row in (ok, failed, running):
        append_record(tmp_path, row)
    assert is_complete(tmp_path, make_run_id(ok["config_hash"], 0))
    assert is_complete(tmp_path, make_run_id(failed["config_hash"], 0))
    assert not is_complete(tmp_path, make_run_id(running["config_hash"], 0))
    assert not is_complete(tmp_path, "0123456789ab-r0")
    with pytest.raises(RecordError):
        append_record(tmp_path, {"status": "ok"})
    with pytest.raises(RecordError):
        is_complete(tmp_path, "../escape")


def test_config_hash_is_stable_and_ignores_volatile_keys():
    a = {"mask": {"name": "fused", "threshold": 1.5}, "seq": {"name": "x", "cache_dir": "/c1"}, "repeat": 0,
         "hydra": {"run": {"dir": "/tmp/a"}}, "records_dir": "/r", "data_root": "/d1"}
    b = {"seq": {"cache_dir": "/c2", "name": "x"}, "repeat": 0, "mask": {"threshold": 1.5, "name": "fused"},
         "hydra": {"run": {"dir": "/tmp/b"}}, "data_root": "/d2"}
    assert config_hash(a) == config_hash(b)
    assert len(config_hash(a)) == 12
    assert config_hash(a) != config_hash({**a, "mask": {"name": "flow", "threshold": 1.5}})
    assert config_hash(a) != config_hash({**a, "repeat": 1})  # two repeats are two runs
    assert make_run_id(config_hash(a), 2) == f"{config_hash(a)}-r2"


def test_provenance_fields():
    info = provenance()
    assert set(info) >= {"git_commit", "dirty", "device", "date", "host", "python", "torch", "libraries"}
    assert "numpy " + np.__version__ in info["libraries"] and "opencv-python-headless" in info["libraries"]
    assert info["git_commit"] == "unknown" or len(info["git_commit"]) == 40
    assert isinstance(info["dirty"], bool)
    assert info["device"]
    assert provenance(repo="/").get("git_commit") == "unknown"


def _cfg(**seq):
    return {"seq": {"name": "synthetic", "preset": "walking", "label": "synth_walking", "frames": 150, "seed": 0,
                    "cache_dir": "/home/a/.cache", **seq},
            "mask": {"name": "fused", "stay": 0.99}, "repeat": 0, "seed": 0, "records_dir": "records",
            "save_figures": True, "bad_frames": "stop"}


def test_cell_identity_groups_repeats_and_seeds_and_splits_anything_else():
    base = records.cell_identity(_cfg())
    again = _cfg(seed=4, cache_dir="/elsewhere")
    again.update(repeat=2, seed=7, records_dir="/r2", save_figures=False)
    assert records.cell_identity(again) == base  # repeats and generator seeds of one configuration: one cell
    assert records.cell_identity({**_cfg(), "timing_group": "peers-1"}) == base  # when it was timed: not the cell
    assert records.cell_identity(_cfg(frames=60)) != base  # a 60-frame run is another row
    assert records.row_of_cell(records.cell_identity(_cfg(frames=60))) != records.row_of_cell(base)
    typo = {**_cfg(), "maks": "fused"}  # `+maks=fused`: an unknown key still changes what was run
    assert records.cell_identity(typo) != base
    other_scene = records.cell_identity(_cfg(preset="box", label="synth_box"))
    assert other_scene != base and records.row_of_cell(other_scene) == records.row_of_cell(base)
    dso = {**_cfg(), "method": {"name": "dso", "preset": 0, "binary": "/a/dso_dataset", "timeout_s": 1800}}
    dso_elsewhere = {**dso, "mask": {"name": "none"}, "method": {**dso["method"], "binary": "/b/dso", "timeout_s": 60}}
    assert records.cell_identity(dso) == records.cell_identity(dso_elsewhere)  # our groups do not configure DSO
    assert records.cell_identity(dso) != records.cell_identity({**dso, "method": {**dso["method"], "preset": 2}})
    assert records.cell_identity({**_cfg(), "mask": {"name": "none"}}) != base  # ... they do configure ours
    real_a = {**_cfg(), "seq": {"name": "bonn", "path": "/data/a/rgbd_bonn_balloon2", "label": "bonn_balloon2"}}
    real_b = {**_cfg(), "seq": {"name": "bonn", "path": "/mnt/b/rgbd_bonn_balloon2/", "label": "bonn_balloon2"}}
    assert records.cell_identity(real_a) == records.cell_identity(real_b)  # same data on two machines


def test_cell_identity_leaves_out_the_map_settings_of_a_run_without_a_map():
    off = {**_cfg(), "mapping": {"enabled": False, "iterations": 12}, "loss": {"name": "paper"},
           "renderer": {"name": "cpu"}}
    other_map = {**off, "mapping": {"enabled": False, "iterations": 6, "keep_up": True}, "loss": {"name": "uniform"}}
    assert records.cell_identity(off) == records.cell_identity(other_map)  # no map is built: nothing differs
    on = {**off, "mapping": {"enabled": True, "iterations": 12}}
    assert records.cell_identity(off) != records.cell_identity(on)  # ... but a run without a map is not one with
    assert records.cell_identity(on) != records.cell_identity({**on, "mapping": {"enabled": True, "iterations": 6}})
    assert records.cell_identity(on) != records.cell_identity({**on, "loss": {"name": "uniform"}})
    assert records.cell_identity({**off, "tracking": {"window": 9}}) != records.cell_identity(off)


def test_export_writes_sorted_compact_lines_and_read_records_takes_them(tmp_path):
    local = tmp_path / "records"
    append_record(local, _row(mask="flow", ate=0.09, run_dir="/tmp/run1"))
    append_record(local, _row(mask="fused", ate=0.05))
    append_record(local, _row(mask="none", status="partial"))  # not a result: not exported
    out = tmp_path / "results" / "records" / "synthetic.jsonl"
    path, count = records.export_records(local, out)
    assert (path, count) == (out, 2)
    lines = out.read_text().splitlines()
    assert [json.loads(line)["run_id"] for line in lines] == sorted(json.loads(line)["run_id"] for line in lines)
    assert all("run_dir" not in json.loads(line) for line in lines) and ": " not in lines[0]
    before = out.read_bytes()
    records.export_records(local, out)
    assert out.read_bytes() == before  # re-exporting the same runs changes nothing
    frame = read_records(out.parent)
    assert sorted(frame["variant.mask"]) == ["flow", "fused"]
    both = read_records(out.parent, local)  # the committed records plus the local folder: each run once
    assert len(both) == 3
    (out.parent / "broken.jsonl").write_text('{"run_id": "a"}\n{oops\n')
    with pytest.raises(RecordError, match=r"broken.jsonl:2"):
        read_records(out.parent)


def test_export_command_names_a_wrong_folder(tmp_path, capsys):
    assert records.main(["export", str(tmp_path / "nowhere"), "--experiment", "x"]) == 2
    assert "has no runs/ folder" in capsys.readouterr().err
    append_record(tmp_path / "r", _row())
    assert records.main(["export", str(tmp_path / "r"), "--experiment", "quick", "--out", str(tmp_path / "o")]) == 0
    assert (tmp_path / "o" / "quick.jsonl").is_file()


def test_a_record_without_cell_hash_takes_it_from_its_run_folder(tmp_path):
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "config.yaml").write_text("seq:\n  label: synth_box\n  seed: 1\nmask:\n  name: fused\nrepeat: 1\n")
    append_record(tmp_path / "records", {**_row(), "run_dir": str(run_dir)})
    out = tmp_path / "synthetic.jsonl"
    records.export_records(tmp_path / "records", out)
    expected = records.cell_identity({"seq": {"label": "synth_box"}, "mask": {"name": "fused"}})
    assert json.loads(out.read_text())["cell_hash"] == expected
