"""The real dso_dataset on a short generated sequence: it initialises, tracks, and its trajectory is scored.

Skipped where the program is not built (`make dso`, or DY3DGS_DSO pointing at a dso_dataset)."""

from __future__ import annotations

import math

import pytest

from peer_testing import real_dso
from repo_testing import compose_config

DSO = real_dso()
pytestmark = pytest.mark.skipif(DSO is None, reason="dso_dataset not built: `make dso` or set DY3DGS_DSO")


@pytest.mark.slow
def test_real_dso_tracks_a_generated_box_sequence(tmp_path):
    from dy3dgs.pipeline import run

    frames = 60
    cfg = compose_config(["method=dso", f"method.binary={DSO}", "seq=synth_box", f"seq.frames={frames}",
                          "save_figures=false", "method.timeout_s=300"], tmp_path)
    metrics = run(cfg, tmp_path / "run")
    assert metrics["status"] == "ok", metrics["error"]
    assert 0 < metrics["frames_tracked"] <= frames and metrics["frames_in_sequence"] == frames
    assert metrics["lost_frames"] == frames - metrics["frames_tracked"]
    assert metrics["ate_rmse_m"] is not None and math.isfinite(metrics["ate_rmse_m"])
    # a static-world odometry on a mostly static rendered room: far below the room's size
    assert metrics["ate_rmse_m"] < 0.5
    assert metrics["mem_peak_mb"] > 10 and metrics["tracking_fps"] > 0
