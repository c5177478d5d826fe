"""A one-line progress display (done/total, rate, time left) for long work, shown only to a person watching.

It writes to a terminal only: not when stderr is a file or pipe (sweep logs, `> log`), and not when the CI
environment variable is set. Callers that run inside a sweep pass `enabled=False`.
"""

from __future__ import annotations

import os
import sys
import time
from typing import TextIO


def wanted(stream: TextIO | None = None) -> bool:
    """True when `stream` (default stderr) is a terminal and no CI variable is set."""
    stream = stream if stream is not None else sys.stderr
    isatty = getattr(stream, "isatty", None)
    return bool(isatty and isatty()) and not os.environ.get("CI")


def _clock(seconds: float) -> str:
    seconds = int(round(seconds))
    return f"{seconds // 60}:{seconds % 60:02d}"


class Progress:
    """`with Progress(...) as progress:` or plain; `progress.update(done)` redraws `label: done/total unit, R unit/s, M:SS left` at most every `every_s`;
    `close()` ends the line. Does nothing unless enabled (default: `wanted(stream)`)."""

    def __init__(self, total: int, label: str, unit: str = "frames", stream: TextIO | None = None,
                 enabled: bool | None = None, every_s: float = 0.5) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = wanted(self.stream) if enabled is None else enabled and wanted(self.stream)
        self.total, self.label, self.unit, self.every_s = int(total), label, unit, every_s
        self.start = time.perf_counter()
        self._last_draw = -float("inf")
        self._drawn = False

    def line(self, done: int, now: float | None = None) -> str:
        """The text shown after `done` units (rate and time left from the mean rate since the start)."""
        elapsed = (now if now is not None else time.perf_counter()) - self.start
        rate = done / elapsed if elapsed > 0 else 0.0
        left = f", {_clock((self.total - done) / rate)} left" if rate > 0 and done < self.total else ""
        return f"{self.label}: {done}/{self.total} {self.unit}, {rate:.1f} {self.unit}/s{left}"

    def update(self, done: int) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self._last_draw < self.every_s and done < self.total:
            return
        self._last_draw = now
        self.stream.write("\r\033[K" + self.line(done, now))
        self.stream.flush()
        self._drawn = True

    def close(self) -> None:
        if self.enabled and self._drawn:
            self.stream.write("\n")
            self.stream.flush()

    def __enter__(self) -> "Progress":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
