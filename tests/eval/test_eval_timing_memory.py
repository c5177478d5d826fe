"""Section timer, FPS helpers and the peak-memory context."""

from __future__ import annotations

import math
import mmap
import time

import pytest

from dy3dgs.eval.memory import PeakMemory, current_rss_mb
from dy3dgs.eval.timing import SectionTimer, Stopwatch, fps, fps_from_ms


def test_section_timer_collects_samples_per_stage():
    timer = SectionTimer()
    for _ in range(3):
        with timer.section("sleep"):
            time.sleep(0.01)
    timer.add_all({"flow": 5.0, "pose": 2.0})
    timer.add("flow", 7.0)
    assert timer.samples("sleep").shape == (3,)
    assert timer.mean_ms("sleep") >= 9.0
    assert timer.mean_ms("flow") == 6.0
    assert timer.total_ms("flow") == 12.0
    assert math.isnan(timer.mean_ms("never"))
    summary = timer.summary()
    assert summary["flow"] == {"mean_ms": 6.0, "median_ms": 6.0, "total_ms": 12.0, "count": 2}
    assert set(timer.names) == {"sleep", "flow", "pose"}


def test_section_is_recorded_when_the_body_raises():
    timer = SectionTimer()
    with pytest.raises(RuntimeError):
        with timer.section("boom"):
            raise RuntimeError("x")
    assert len(timer.samples("boom")) == 1


def test_fps_helpers():
    assert fps(30, 2.0) == 15.0
    assert math.isnan(fps(10, 0.0))
    assert fps_from_ms([50.0, 50.0, 100.0]) == pytest.approx(15.0)
    watch = Stopwatch()
    time.sleep(0.005)
    assert watch.restart() >= 4.0
    assert watch.elapsed_ms < 1000.0


def test_peak_memory_sees_a_large_allocation():
    baseline = current_rss_mb()
    with PeakMemory() as mem:
        # a fresh anonymous mapping, every page written: malloc could hand back memory an earlier test freed
        # (already resident), which would not raise the RSS at all
        block = mmap.mmap(-1, 40 * 2**20)
        for offset in range(0, len(block), mmap.PAGESIZE):
            block[offset] = 1
    block.close()
    assert mem.peak_rss_mb is not None and mem.peak_rss_mb >= 40.0
    if baseline is not None:
        assert mem.peak_rss_mb >= baseline + 30.0
    assert mem.cuda_peak_mb is None or mem.cuda_peak_mb >= 0.0
    assert set(mem.as_dict()) == {"mem_peak_mb", "cuda_peak_mb"}


def _touch_mb(mb: int) -> None:
    """Make the RSS peak at least `mb` above now: a fresh anonymous mapping, every page written, then freed."""
    block = mmap.mmap(-1, mb * 2**20)
    for offset in range(0, len(block), mmap.PAGESIZE):
        block[offset] = 1
    block.close()


def test_peak_memory_is_the_process_high_water_mark():
    """What the process used before the block (loading, generating the sequence) counts: the figure is the
    process's peak, as /usr/bin/time and getrusage report it, never a peak reset at the block's start."""
    import resource

    before = current_rss_mb()
    _touch_mb(120)
    with PeakMemory() as mem:
        pass
    assert mem.peak_rss_mb >= resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0 - 1e-6
    if before is not None:
        assert mem.peak_rss_mb >= before + 100.0


class _FakeCuda:
    """Stands in for torch.cuda on a machine without a GPU, to exercise the CUDA branch."""

    def __init__(self):
        self.reset_calls = 0

    def is_available(self):
        return True

    def reset_peak_memory_stats(self):
        self.reset_calls += 1

    def synchronize(self):
        pass

    def max_memory_allocated(self):
        return 3 * 2**20

    def current_device(self):
        return 0

    def get_device_name(self, index):
        return "Fake GPU"


def test_cuda_peak_is_read_when_torch_sees_a_gpu(monkeypatch):
    import sys
    import types

    from dy3dgs.report.records import provenance

    cuda = _FakeCuda()
    monkeypatch.setitem(sys.modules, "torch", types.SimpleNamespace(cuda=cuda, __version__="0.0-fake"))
    with PeakMemory() as mem:
        pass
    assert cuda.reset_calls == 1
    assert mem.cuda_peak_mb == 3.0
    info = provenance()
    assert info["device"] == "Fake GPU" and info["torch"] == "0.0-fake"
