"""Peak memory of a run: the process's peak RSS (MB) and, on a GPU, the CUDA peak allocated (MB).

The RSS figure is the process's true high-water mark since it started: the larger of Linux's VmHWM
(/proc/self/status) and `resource.getrusage(RUSAGE_SELF).ru_maxrss`, which is what `/usr/bin/time` reports. It is
never reset to the start of a block: a run's memory includes what it loaded and generated before its first
frame, and a reset figure (VmHWM after /proc/self/clear_refs) came out below the process's real peak (436 vs
673 MB on the default run). MB = 2**20 bytes.
"""

from __future__ import annotations

import resource
import sys
from pathlib import Path

_STATUS = Path("/proc/self/status")


def _status_kb(field: str) -> float | None:
    try:
        for line in _STATUS.read_text().splitlines():
            if line.startswith(field + ":"):
                return float(line.split()[1])
    except (OSError, ValueError, IndexError):
        return None
    return None


def current_rss_mb() -> float | None:
    """Resident set size now (MB), or None where /proc is unavailable."""
    kb = _status_kb("VmRSS")
    return kb / 1024.0 if kb is not None else None


def peak_rss_mb() -> float:
    """The process's peak resident set size since it started (MB): max(VmHWM, ru_maxrss)."""
    # ru_maxrss is KB on Linux, bytes on macOS; it survives a VmHWM reset by anything else in the process
    rusage_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / (1024.0 if sys.platform == "darwin" else 1.0)
    return max(_status_kb("VmHWM") or 0.0, rusage_kb) / 1024.0


def _cuda():
    """torch.cuda when torch is already loaded and sees a GPU, else None (an unloaded torch used no GPU)."""
    torch = sys.modules.get("torch")
    try:
        if torch is not None and torch.cuda.is_available():
            return torch.cuda
    except Exception:  # a broken CUDA set-up means no CUDA figure, not a failed run
        return None
    return None


class PeakMemory:
    """`with PeakMemory() as mem: ...` then `mem.peak_rss_mb` (the process's high-water mark, see the module
    docstring), `mem.cuda_peak_mb` (the block's CUDA peak; None without a GPU).

    Peaks are read on exit (also when the block raises); `as_dict()` gives the record fields.
    """

    def __init__(self) -> None:
        self.peak_rss_mb: float | None = None
        self.cuda_peak_mb: float | None = None

    def __enter__(self) -> "PeakMemory":
        cuda = _cuda()
        if cuda is not None:
            cuda.reset_peak_memory_stats()
        return self

    def __exit__(self, *exc) -> None:
        self.peak_rss_mb = peak_rss_mb()
        cuda = _cuda()
        if cuda is not None:
            cuda.synchronize()
            self.cuda_peak_mb = cuda.max_memory_allocated() / 2**20
        return None

    def as_dict(self) -> dict[str, float | None]:
        return {"mem_peak_mb": self.peak_rss_mb, "cuda_peak_mb": self.cuda_peak_mb}
