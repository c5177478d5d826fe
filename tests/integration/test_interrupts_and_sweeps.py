"""Nothing is lost: Ctrl-C saves a partial run; a killed sweep, started again, finishes without duplicates."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from repo_testing import REPO

QUICK_CELLS = 2 * 3 * 2  # experiment=quick: 2 sequences x 3 masks x 2 pose updates


def _wait_for(predicate, timeout_s: float, proc: subprocess.Popen | None = None) -> bool:
    deadline = time.time() + timeout_s
    while time.time() < deadline:
        if predicate():
            return True
        if proc is not None and proc.poll() is not None:
            return predicate()
        time.sleep(0.2)
    return False


def test_ctrl_c_saves_partial_trajectory_and_marks_it(tmp_path):
    out = tmp_path / "run"
    # the slowest front end (Farneback flow, iterated pose: about 19 FPS here), so that the run is still tracking
    # when Ctrl-C comes; the default one tracks the 150 frames in about 3 s
    proc = subprocess.Popen(
        [sys.executable, "bench.py", "seq.frames=300", "mapping.enabled=false", "save_figures=false",
         "flow=farneback", "pose=iterative",
         f"records_dir={tmp_path / 'records'}", f"hydra.run.dir={out}"],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    # wait until the run is past its set-up (config written) and has tracked for a moment
    assert _wait_for(lambda: (out / "config.yaml").exists(), 300, proc), proc.communicate()[1][-2000:]
    time.sleep(2.0)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode != 0
    assert "partial" in stderr
    # the run's own account when it did not save (a first CI run once failed here without showing why)
    assert (out / "metrics.json").exists(), f"no metrics.json; the run's stderr ends:\n{stderr[-3000:]}"
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "partial"
    assert 0 < metrics["frames"] < metrics["frames_in_sequence"]
    rows = [line for line in (out / "trajectory.txt").read_text().splitlines() if not line.startswith("#")]
    assert len(rows) == metrics["frames"]
    assert not list(out.glob("*.tmp*")), "a half-written file was left behind"


def _sweep(tmp_path: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "dy3dgs.sweep", "experiment=quick", "seq.frames=12",
         f"records_dir={tmp_path / 'records'}", f"hydra.sweep.dir={tmp_path / 'sweep'}"],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True,
    )


def _records(tmp_path: Path) -> list[dict]:
    return [json.loads(p.read_text()) for p in sorted((tmp_path / "records" / "runs").glob("*.json"))]


def test_killed_sweep_resumes_without_rerunning_or_duplicating(tmp_path):
    proc = _sweep(tmp_path)
    assert _wait_for(lambda: len(_records(tmp_path)) >= 3, 600, proc), proc.communicate()[0][-3000:]
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=60)
    done_before = {r["run_id"]: (tmp_path / "records" / "runs" / f"{r['run_id']}.json").stat().st_mtime_ns
                   for r in _records(tmp_path) if r["status"] == "ok"}
    assert 0 < len(done_before) < QUICK_CELLS

    again = _sweep(tmp_path)
    output, _ = again.communicate(timeout=900)
    assert again.returncode == 0, output[-3000:]
    rows = _records(tmp_path)
    assert len(rows) == QUICK_CELLS
    assert len({r["run_id"] for r in rows}) == QUICK_CELLS
    assert all(r["status"] in ("ok", "failed") for r in rows)
    for run_id, mtime in done_before.items():
        assert (tmp_path / "records" / "runs" / f"{run_id}.json").stat().st_mtime_ns == mtime, "rerun a done cell"
    cells = {(r["sequence"], r["variant_mask"], r["variant_pose"]) for r in rows}
    assert len(cells) == QUICK_CELLS
