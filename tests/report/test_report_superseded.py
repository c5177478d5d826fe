"""Superseded configurations leave the tables (the same variant re-measured later from another commit), and one
variant's rows on sequences they never share are one row."""

from __future__ import annotations

from dy3dgs.report import collate, tables
from dy3dgs.report.records import append_record, cell_identity, config_hash


def _run(d, sequence, seed, ate_cm, commit, when, setting=0, frames=300, label=None):
    """One record of ours on `sequence`/`seed`; `setting` stands for any default the commit changed (it enters
    the configuration's hash), `label` for a sequence setting (a camera path) that enters it as well."""
    cfg = {"method": {"name": "dy3dgs"}, "tracking": {"setting": setting},
           "seq": {"label": label or sequence, "frames": frames, "seed": seed}}
    h = config_hash(cfg)
    append_record(d, {"run_id": f"{h}-s{seed}", "config_hash": h, "cell_hash": cell_identity(cfg), "status": "ok",
                      "sequence": label or sequence, "sequence_seed": seed, "data_kind": "synthetic",
                      "variant": {"method": "dy3dgs", "mask": "fused", "pose": "single_pass", "flow": "dis"},
                      "ate_rmse_m": ate_cm / 100, "frames_in_sequence": frames, "recorded_at": when,
                      "provenance": {"git_commit": commit}})


def _labels(d):
    frame, superseded = collate.drop_superseded(tables._frame([d]))
    work = collate.assign_rows(frame)
    return work, superseded


def test_a_rerun_from_a_later_commit_supersedes_the_older_configuration(tmp_path):
    d = tmp_path / "records"
    for seed in (0, 1):
        _run(d, "synth_box", seed, 5.0, "aaa", f"2026-12-01T10:0{seed}:00", setting=1)
        _run(d, "synth_box", seed, 1.0, "bbb", f"2026-12-02T10:0{seed}:00", setting=2)
    work, superseded = _labels(d)
    assert set(work["_label"]) == {"Ours (fused+single_pass)"}
    assert sorted(100 * work["ate_rmse_m"]) == [1.0, 1.0]
    assert (superseded.runs, superseded.configurations, superseded.sequences) == (2, 1, ("synth_box",))
    assert "2 runs of 1 older configurations" in superseded.line()
    # nothing is lost: the option keeps both, told apart by their hashes
    everything = collate.assign_rows(tables._frame([d]))
    assert len(set(everything["_label"])) == 2 and all("[config" in x for x in everything["_label"])


def test_configurations_of_one_commit_or_another_length_stay(tmp_path):
    d = tmp_path / "records"
    # the same commit, a deliberate setting: both kept
    _run(d, "synth_box", 0, 5.0, "aaa", "2026-12-01T10:00:00", setting=1)
    _run(d, "synth_box", 0, 1.0, "aaa", "2026-12-01T11:00:00", setting=2)
    # a later commit, but another sequence length: not the same measurement, kept
    _run(d, "synth_walking", 0, 3.0, "aaa", "2026-12-01T10:00:00", setting=1, frames=150)
    _run(d, "synth_walking", 0, 2.0, "bbb", "2026-12-02T10:00:00", setting=2, frames=300)
    work, superseded = _labels(d)
    assert superseded.runs == 0 and superseded.line() == ""
    assert len(work) == 4 and len(set(work["_label"])) == 2


def test_one_variant_on_sequences_it_never_shares_is_one_row(tmp_path):
    d = tmp_path / "records"
    # the peers' scene and its handheld replay: the replay's camera path makes another configuration hash
    _run(d, "synth_box", 0, 1.0, "aaa", "2026-12-01T10:00:00")
    _run(d, "synth_box", 0, 2.0, "aaa", "2026-12-01T10:05:00", label="synth_box_handheld")
    work, _ = _labels(d)
    assert set(work["_label"]) == {"Ours (fused+single_pass)"} and work["_row"].nunique() == 1
    # a third configuration meeting the first on its sequence stays a row of its own
    _run(d, "synth_box", 0, 3.0, "aaa", "2026-12-01T10:10:00", frames=150)
    work, _ = _labels(d)
    assert work["_row"].nunique() == 2 and all("[config" in x for x in work["_label"])


def test_the_readme_says_what_was_left_out(tmp_path):
    d = tmp_path / "records"
    _run(d, "synth_box", 0, 5.0, "aaa", "2026-12-01T10:00:00", setting=1)
    _run(d, "synth_box", 0, 1.0, "bbb", "2026-12-02T10:00:00", setting=2)
    tables.make_tables([d], tmp_path / "out")
    text = (tmp_path / "out" / "README.md").read_text()
    assert "Superseded runs left out: 1 runs of 1 older configurations (on synth_box)" in text
    tables.make_tables([d], tmp_path / "all", all_configurations=True)
    assert "Superseded" not in (tmp_path / "all" / "README.md").read_text()
