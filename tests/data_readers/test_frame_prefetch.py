"""The read-ahead frame reader: same frames, same order, same error rule as reading in turn."""

import threading

import pytest

from dy3dgs.data.base import readable_frames
from dy3dgs.errors import DatasetError


class _Frames:
    """Frames are their index; `bad` indices raise the reader's DatasetError; records which thread read each."""

    def __init__(self, n, bad=()):
        self.n, self.bad, self.threads = n, set(bad), []

    def __len__(self):
        return self.n

    def frame(self, index):
        self.threads.append(threading.current_thread().name)
        if index in self.bad:
            raise DatasetError(f"frame {index} is corrupt")
        return index


@pytest.mark.parametrize("prefetch", [0, 1, 4])
def test_prefetch_yields_the_same_frames_and_skips_in_order(prefetch):
    skipped = []
    frames = list(readable_frames(_Frames(9, bad={2, 7}), True, skipped.append, prefetch=prefetch))
    assert frames == [(i, i) for i in (0, 1, 3, 4, 5, 6, 8)]
    assert skipped == [2, 7]


def test_prefetch_reads_on_a_background_thread_and_raises_at_the_bad_frame():
    sequence = _Frames(6, bad={3})
    seen = []
    with pytest.raises(DatasetError, match="frame 3"):
        for index, _ in readable_frames(sequence, False, prefetch=2):
            seen.append(index)
    assert seen == [0, 1, 2]
    assert set(sequence.threads) == {"frame-reader"}


def test_a_consumer_that_stops_early_stops_the_reader():
    sequence = _Frames(10_000)
    frames = readable_frames(sequence, False, prefetch=2)
    assert next(frames) == (0, 0)
    frames.close()
    assert not any(t.name == "frame-reader" for t in threading.enumerate())
    assert len(sequence.threads) < 10
