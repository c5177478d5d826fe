"""conf/experiment/peers.yaml: ours and DSO on the five generated scenes x three generator seeds, 300 frames."""

from __future__ import annotations

import pytest
from hydra import compose, initialize_config_dir

from repo_testing import CONF


def test_peers_sweep_runs_both_methods_on_every_scene_and_three_seeds():
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose("config", overrides=["+experiment=peers"], return_hydra_config=True)
    params = {k: str(v).split(",") for k, v in cfg.hydra.sweeper.params.items()}
    assert params["method"] == ["dy3dgs", "dso"]
    assert params["seq"] == ["synth_walking", "synth_balloon", "synth_box", "synth_static_camera_person",
                             "synth_static"]
    assert params["seq.seed"] == ["0", "1", "2"]
    assert cfg.seq.frames == 300 and cfg.method.name == "dy3dgs"
    # the cells of the sweep: 300 frames on every scene (the experiment's value survives the seq= choice), and
    # DSO's cells compose with its settings
    for scene in params["seq"]:
        with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
            cell = compose("config", overrides=["+experiment=peers", f"seq={scene}", "method=dso", "seq.seed=2"])
        assert cell.seq.frames == 300 and cell.seq.seed == 2 and cell.method.preset == 0


@pytest.mark.slow
def test_the_sweep_then_dso_repeats_as_the_experiment_says(tmp_path):
    """`make ablation experiment=peers` on one tiny cell per method, then `repeats=3 OVERRIDES=method=dso`: DSO's
    repeats 1 and 2 are added, the finished cells are not run again (a fake dso_dataset stands in for DSO)."""
    import json
    import os
    import subprocess
    import sys

    from peer_testing import FRAMES, write_fake_dso
    from repo_testing import REPO

    env = dict(os.environ, DY3DGS_DSO=str(write_fake_dso(tmp_path / "bin")), DY3DGS_RECORDS=str(tmp_path / "records"))
    small = [f"seq.frames={FRAMES}", "seq=synth_box", "seq.seed=0", "mapping.enabled=false",
             f"hydra.sweep.dir={tmp_path / 'sweep'}"]

    def sweep(*words):
        done = subprocess.run([sys.executable, "-m", "dy3dgs.sweep", "experiment=peers", *words, *small], cwd=REPO,
                              env=env, capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, done.stderr[-2000:]
        return {p.name: json.loads(p.read_text()) for p in (tmp_path / "records" / "runs").glob("*.json")}

    first = sweep()
    assert sorted((r["variant_method"], r["repeat"], r["status"]) for r in first.values()) == [
        ("dso", 0, "ok"), ("dy3dgs", 0, "ok")]
    second = sweep("repeats=3", "method=dso")
    assert sorted((r["variant_method"], r["repeat"]) for r in second.values()) == [
        ("dso", 0), ("dso", 1), ("dso", 2), ("dy3dgs", 0)]
    assert all(second[name]["recorded_at"] == row["recorded_at"] for name, row in first.items())
