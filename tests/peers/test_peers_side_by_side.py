"""The side-by-side timing script: ours (tracking only) and the peer back to back, records sharing a timing group."""

from __future__ import annotations

import json
from pathlib import Path

from peer_testing import FRAMES, write_fake_dso


def test_pairs_alternate_and_share_one_timing_group(tmp_path, monkeypatch, capsys):
    from dy3dgs.peers.side_by_side import main

    monkeypatch.setenv("DY3DGS_DSO", str(write_fake_dso(tmp_path / "bin")))
    records = tmp_path / "records"
    code = main(["--pairs", "2", "--out", str(tmp_path / "out"), "--peer-override", "method.timeout_s=60",
                 "seq=synth_box", f"seq.frames={FRAMES}", f"records_dir={records}"])
    assert code == 0
    rows = [json.loads(p.read_text()) for p in (records / "runs").glob("*.json")]
    assert sorted(r["variant_method"] for r in rows) == ["dso", "dso", "dy3dgs", "dy3dgs"]
    assert len({r["timing_group"] for r in rows}) == 1 and rows[0]["timing_group"].endswith("-dso")
    ours = [r for r in rows if r["variant_method"] == "dy3dgs"]
    assert all(r["mapping_ms_per_kf"] is None for r in ours)  # tracking only
    assert sorted(r["repeat"] for r in ours) == [0, 1]
    assert all(r["peer_settings"]["timeout_s"] == 60 for r in rows if r["variant_method"] == "dso")
    # pair 0 runs ours first, pair 1 the peer first
    done = {(r["variant_method"], r["repeat"]): (Path(r["run_dir"]) / "metrics.json").stat().st_mtime_ns
            for r in rows}
    assert done[("dy3dgs", 0)] < done[("dso", 0)] and done[("dso", 1)] < done[("dy3dgs", 1)]
    printed = capsys.readouterr().out
    assert "median ratio ours/dso" in printed and printed.count("pair ") == 2
