"""`method=dso` through the pipeline with a fake dso_dataset: the program lookup, the run record, failures, the
method axis in variants and run identities."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from peer_testing import FRAMES, box_sequence, write_fake_dso
from repo_testing import REPO, compose_config

from dy3dgs.peers.dso import DsoNotBuilt, find_binary



@pytest.fixture
def fake_dso(tmp_path) -> Path:
    return write_fake_dso(tmp_path / "bin")


def run_dso(tmp: Path, binary: Path, *overrides: str, name: str = "run"):
    from dy3dgs.pipeline import run

    cfg = compose_config(["method=dso", f"method.binary={binary}", f"seq.frames={FRAMES}", "seq=synth_box",
                          "save_figures=false", *overrides], tmp)
    return run(cfg, tmp / name), tmp / name


# --- finding the program -------------------------------------------------------------------------------------
def test_missing_program_says_how_to_build_it(tmp_path, monkeypatch):
    monkeypatch.delenv("DY3DGS_DSO", raising=False)
    with pytest.raises(DsoNotBuilt, match=r"no dso_dataset at .*/dso/build/bin/dso_dataset\); build it with `make dso`"):
        find_binary(None, tmp_path)
    with pytest.raises(DsoNotBuilt, match=r"method.binary=/nowhere/dso_dataset is not an executable.*make dso"):
        find_binary("/nowhere/dso_dataset", tmp_path)


def test_program_lookup_order_config_then_environment_then_build_location(tmp_path, monkeypatch, fake_dso):
    default = write_fake_dso(tmp_path / "cache" / "dso" / "build" / "bin")
    monkeypatch.delenv("DY3DGS_DSO", raising=False)
    assert find_binary(None, tmp_path / "cache") == default
    monkeypatch.setenv("DY3DGS_DSO", str(fake_dso))
    assert find_binary(None, tmp_path / "cache") == fake_dso
    other = write_fake_dso(tmp_path / "other")
    assert find_binary(str(other), tmp_path / "cache") == other


def test_bench_without_the_program_is_one_line(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "DY3DGS_DSO"} | {"DY3DGS_CACHE": str(tmp_path / "cache")}
    done = subprocess.run([sys.executable, "bench.py", "method=dso", f"records_dir={tmp_path / 'records'}",
                           f"hydra.run.dir={tmp_path / 'run'}"], cwd=REPO, env=env, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: DSO is not built") and "make dso" in lines[0]
    assert not (tmp_path / "records").exists()


# --- a run through the pipeline ------------------------------------------------------------------------------
def test_dso_run_writes_the_same_record_as_ours(tmp_path, fake_dso):
    metrics, out = run_dso(tmp_path, fake_dso)
    for name in ("config.yaml", "trajectory.txt", "metrics.json", "dso_result_all.txt", "dso_output.txt"):
        assert (out / name).is_file(), name
    stored = json.loads(next((tmp_path / "records" / "runs").glob("*.json")).read_text())
    assert stored["run_id"] == metrics["run_id"] and stored["status"] == "ok"
    assert stored["variant"]["method"] == stored["variant_method"] == "dso"
    assert stored["variant_mask"] == "none" and stored["variant_label"] == "dso"
    # the fake tracks frames 5.. of the 24: tracked, lost, keyframes (every 5th) all from its files
    assert stored["frames_tracked"] == stored["frames"] == FRAMES - 5 and stored["lost_frames"] == 5
    assert stored["frames_in_sequence"] == FRAMES and stored["keyframes"] == 4
    assert stored["ate_alignment"] == "sim3" and np.isfinite(stored["ate_rmse_m"])
    assert stored["ate_rmse_kf_m"] is not None
    assert stored["mem_peak_mb"] > 0 and stored["wall_s"] > 0
    assert stored["tracking_fps"] == pytest.approx(FRAMES / stored["wall_s"])
    assert stored["reinitialisations"] == 0 and stored["dso_gave_up"] is False
    # the program was run as the brief says: no GUI, no logs, no sample output
    args = stored["dso_command"].split()
    assert {"preset=0", "mode=1", "nogui=1", "quiet=1", "nolog=1"} <= set(args)
    assert not any(a.startswith("sampleoutput") for a in args)


def test_trajectory_is_at_our_frame_timestamps(tmp_path, fake_dso):
    from dy3dgs.eval.trajectory_io import read_tum_trajectory

    metrics, out = run_dso(tmp_path, fake_dso)
    est = read_tum_trajectory(out / "trajectory.txt")
    sequence = box_sequence()
    ours = np.array([sequence.frame(i).timestamp for i in range(5, FRAMES)])
    np.testing.assert_array_equal(est.timestamps, ours)
    np.testing.assert_allclose(est.positions[:, 0], 0.01 * np.arange(5, FRAMES), atol=1e-6)


@pytest.mark.parametrize("mode, reason", [("crash", "exited with code 3"), ("noresult", "no result_all.txt"),
                                          ("hang", "timeout_s=2")])
def test_a_failing_program_is_a_failed_run_with_its_reason(tmp_path, fake_dso, monkeypatch, mode, reason):
    monkeypatch.setenv("FAKE_DSO", mode)
    metrics, out = run_dso(tmp_path, fake_dso, "method.timeout_s=2")
    assert metrics["status"] == "failed" and reason in metrics["error"]
    assert metrics["frames_tracked"] == 0 and metrics["ate_rmse_m"] is None
    assert json.loads((out / "metrics.json").read_text())["status"] == "failed"


def test_lost_and_reinitialised_runs_are_counted(tmp_path, fake_dso, monkeypatch):
    monkeypatch.setenv("FAKE_DSO", "lost")
    metrics, _ = run_dso(tmp_path, fake_dso, name="lost")
    assert metrics["dso_gave_up"] is True and metrics["frames_tracked"] == 8
    assert metrics["frames_processed"] == 14  # it stops after the frame it lost (index 13)
    monkeypatch.setenv("FAKE_DSO", "reset")
    metrics, _ = run_dso(tmp_path, fake_dso, name="reset")
    assert metrics["reinitialisations"] == 2


# --- the method axis -----------------------------------------------------------------------------------------
def test_ours_records_name_the_method_and_keep_their_identity():
    from dy3dgs.pipeline import run_identity, variant_of
    from dy3dgs.report import records
    from omegaconf import OmegaConf

    cfg = compose_config([])
    assert variant_of(cfg)["method"] == "dy3dgs"
    # the identity is that of the config before the method group and timing_group existed
    plain = OmegaConf.to_container(cfg, resolve=True)
    del plain["method"], plain["timing_group"]
    for key in ("records_dir", "cache_dir", "data_root", "save_figures", "bad_frames"):
        plain.pop(key, None)
    plain["seq"].pop("cache_dir")
    assert run_identity(cfg) == records.config_hash(plain)
    assert run_identity(compose_config(["timing_group=g1"])) != run_identity(cfg)


def test_a_peer_identity_ignores_our_groups_and_where_the_program_is():
    from dy3dgs.pipeline import run_identity

    base = run_identity(compose_config(["method=dso"]))
    assert base == run_identity(compose_config(["method=dso", "mask=flow", "tracking.ba_window=6"]))
    assert base == run_identity(compose_config(["method=dso", "method.binary=/opt/x", "method.timeout_s=5"]))
    assert base != run_identity(compose_config(["method=dso", "method.preset=2"]))
    assert base != run_identity(compose_config(["method=dso", "repeat=1"]))
    assert base != run_identity(compose_config([]))
