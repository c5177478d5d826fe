"""Long work shows its progress on a terminal, and stays quiet in logs, pipes, sweeps and CI."""

from __future__ import annotations

import io
import sys

import pytest

from dy3dgs.progress import Progress
from repo_testing import compose_config


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.fixture
def terminal(monkeypatch):
    """A terminal as stderr, for the test body (pytest's capture sets sys.stderr again after fixtures run)."""
    monkeypatch.delenv("CI", raising=False)
    stream = Terminal()

    def attach():
        monkeypatch.setattr(sys, "stderr", stream)
        return stream

    return attach


def test_the_line_says_frames_done_rate_and_time_left():
    progress = Progress(100, "synth_walking", stream=Terminal(), enabled=True)
    assert progress.line(25, now=progress.start + 5.0) == "synth_walking: 25/100 frames, 5.0 frames/s, 0:15 left"


def test_it_draws_on_a_terminal_only(terminal, monkeypatch):
    terminal = terminal()
    for stream, env in ((terminal, None), (io.StringIO(), None), (Terminal(), "true")):
        if env:
            monkeypatch.setenv("CI", env)
        with Progress(3, "job", stream=stream, every_s=0.0) as progress:
            for done in (1, 2, 3):
                progress.update(done)
        expected = stream is terminal
        assert ("job: 3/3 frames" in stream.getvalue()) is expected, (type(stream), env)


def test_a_run_shows_progress_on_a_terminal_and_not_in_a_sweep(tmp_path, terminal):
    from dy3dgs.sweep_job import run_job

    terminal = terminal()
    overrides = ["seq.frames=12", "mapping.enabled=false", "save_figures=false"]
    run_job(compose_config(overrides, tmp_path), tmp_path / "single", in_sweep=False)
    assert "synth_walking: 12/12 frames" in terminal.getvalue()
    terminal.seek(0)
    terminal.truncate()
    run_job(compose_config([*overrides, "repeat=1"], tmp_path), tmp_path / "cell", in_sweep=True)
    assert "frames" not in terminal.getvalue()


def test_synth_shows_progress_on_a_terminal(tmp_path, terminal):
    from dy3dgs.cli import main

    terminal = terminal()
    assert main(["synth", "static", "--out", str(tmp_path), "--frames", "3"]) == 0
    assert "3/3 frames" in terminal.getvalue()
