"""What makes a run's record trustworthy: repeats are different runs, the record says what data it ran on and
which table cell it is, config typos and bad ground truth fail before the first frame, outputs are readable."""

from __future__ import annotations

import json
import os
import shutil
import stat
from pathlib import Path

import numpy as np
import pytest

from dy3dgs.errors import ConfigError, DatasetError
from repo_testing import compose_config

# the default config (synth_walking, fused mask, single pass, depth=map), short and without the map
QUICK = ["mapping.enabled=false", "save_figures=false"]
SHORT = ["seq.frames=30", *QUICK]


def _run(tmp: Path, name: str, *overrides: str) -> tuple[dict, np.ndarray]:
    from dy3dgs.pipeline import run

    metrics = run(compose_config([*SHORT, *overrides], tmp), tmp / name)
    return metrics, np.loadtxt(tmp / name / "trajectory.txt")


@pytest.fixture(scope="module")
def repeats(tmp_path_factory):
    # 60 frames: the seeded parts (RANSAC subsets of the ego guess on the map, BA point subsets) act only once the
    # monocular map has two keyframes; the first 30 frames of this sequence can pass without any of them
    tmp = tmp_path_factory.mktemp("repeats")
    return {name: _run(tmp, name, "seq.frames=60", *overrides) for name, overrides in
            {"r0": ["repeat=0"], "r1": ["repeat=1"], "r1_again": ["repeat=1"]}.items()}


def test_two_repeats_of_the_default_are_two_runs(repeats):
    (m0, t0), (m1, t1) = repeats["r0"], repeats["r1"]
    assert m0["status"] == m1["status"] == "ok"
    assert t0.shape == t1.shape
    assert not np.array_equal(t0[:, 1:], t1[:, 1:]), "repeat=1 gave repeat=0's trajectory bit for bit"
    assert (m0["run_seed"], m1["run_seed"]) == (0, 1)


def test_the_same_repeat_gives_the_same_trajectory(repeats):
    assert np.array_equal(repeats["r1"][1], repeats["r1_again"][1])


def test_repeats_share_a_cell_and_the_record_says_the_data_is_synthetic(repeats):
    (m0, _), (m1, _) = repeats["r0"], repeats["r1"]
    assert m0["cell_hash"] == m1["cell_hash"] and m0["run_id"] != m1["run_id"]
    assert m0["data_kind"] == "synthetic"
    record = json.loads(next(Path(m0["run_dir"]).parent.glob("records/runs/*.json")).read_text())
    assert record["data_kind"] == "synthetic" and "cell_hash" in record


def test_component_seeds_follow_the_run_seed():
    from dy3dgs.run_config import run_seed, seeded

    cfg = compose_config(["seed=3", "repeat=2", "tracking.seed=10"])
    assert run_seed(cfg) == 5
    assert seeded(cfg.tracking, run_seed(cfg))["seed"] == 15
    for group in ("pose", "mask", "mapping"):
        assert seeded(cfg[group], run_seed(cfg))["seed"] == 5, group


@pytest.mark.parametrize("override, expected", [
    ("+maks=fused", "unknown config key 'maks'; did you mean mask=...?"),
    ("+sed=3", "did you mean seed="),
    ("+tracking.keyframe_evry=5", "did you mean tracking.keyframe_every="),
    ("+mapping.no_such_option=1", "unknown config key 'mapping.no_such_option'"),
])
def test_an_unknown_key_fails_before_the_run(tmp_path, override, expected):
    from dy3dgs.pipeline import run

    with pytest.raises(ConfigError, match=expected.replace("?", r"\?").replace(".", r"\.")):
        run(compose_config([*SHORT, override], tmp_path), tmp_path / "out")
    assert not (tmp_path / "out").exists() and not (tmp_path / "records").exists()


def test_keys_meant_for_additions_are_accepted():
    from dy3dgs.run_config import check_config

    check_config(compose_config(["+seq.knobs.people=1", "+mask.flow.min_region_px=5", "+experiment=quick"]))


def test_a_sequence_without_its_path_names_the_option(tmp_path):
    from dy3dgs.pipeline import run

    with pytest.raises(ConfigError, match=r"seq=tum needs seq\.path: add seq\.path=DIR"):
        run(compose_config([*QUICK, "seq=tum"], tmp_path), tmp_path / "out")


@pytest.fixture(scope="module")
def tum_copy(tmp_path_factory) -> Path:
    from dy3dgs.data.synthetic import write_sequence

    return write_sequence(tmp_path_factory.mktemp("gt"), preset="walking", layout="tum", frames=20, seed=1,
                          name="rgbd_dataset_freiburg3_gt_check")


def _tracker_must_not_run(monkeypatch):
    from dy3dgs.tracking.tracker import Tracker

    def track(*_):
        raise AssertionError("a frame was tracked before the ground truth was checked")

    monkeypatch.setattr(Tracker, "track", track)


def test_a_corrupt_ground_truth_fails_before_the_first_frame(tmp_path, tum_copy, monkeypatch):
    from dy3dgs.pipeline import run

    folder = tmp_path / tum_copy.name
    shutil.copytree(tum_copy, folder)
    lines = (folder / "groundtruth.txt").read_text().splitlines()
    lines[7] = lines[7].rsplit(" ", 1)[0] + " abc"
    (folder / "groundtruth.txt").write_text("\n".join(lines) + "\n")
    _tracker_must_not_run(monkeypatch)
    with pytest.raises(DatasetError, match=r"groundtruth\.txt:8: qw 'abc' is not a number"):
        run(compose_config([*QUICK, "seq=tum", f"seq.path={folder}"], tmp_path), tmp_path / "out")


def test_ground_truth_of_another_time_span_fails_before_the_first_frame(tmp_path, tum_copy, monkeypatch):
    """Today such a run tracks every frame and then reports no ATE; it must fail at once instead."""
    from dy3dgs.pipeline import run

    folder = tmp_path / tum_copy.name
    shutil.copytree(tum_copy, folder)
    rows = [line.split() for line in (folder / "groundtruth.txt").read_text().splitlines()
            if not line.startswith("#")]
    shifted = [" ".join([f"{float(r[0]) + 1000.0:.6f}", *r[1:]]) for r in rows]
    (folder / "groundtruth.txt").write_text("# shifted\n" + "\n".join(shifted) + "\n")
    _tracker_must_not_run(monkeypatch)
    with pytest.raises(DatasetError, match="no frame could be evaluated"):
        run(compose_config([*QUICK, "seq=tum", f"seq.path={folder}"], tmp_path), tmp_path / "out")


def test_outputs_follow_the_users_umask_and_memory_is_the_process_peak(tmp_path, tum_copy):
    import resource

    from dy3dgs.pipeline import run

    previous = os.umask(0o022)
    try:
        metrics = run(compose_config([*QUICK, "seq=tum", f"seq.path={tum_copy}"], tmp_path), tmp_path / "out")
    finally:
        os.umask(previous)
    # the process's high-water mark, as getrusage and /usr/bin/time report it (2 MB: what writing the record took)
    assert metrics["mem_peak_mb"] >= resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0 - 2.0
    record = next((tmp_path / "records" / "runs").glob("*.json"))
    for path in (tmp_path / "out" / "metrics.json", tmp_path / "out" / "config.yaml",
                 tmp_path / "out" / "trajectory.txt", record):
        assert stat.S_IMODE(path.stat().st_mode) == 0o644, path
    assert metrics["data_kind"] == "synthetic"  # the generator's marker, under a TUM-looking folder name
