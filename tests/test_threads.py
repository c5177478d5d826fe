"""dy3dgs.threads: numpy's BLAS runs single-threaded inside a run and goes back to its setting after."""

from __future__ import annotations

import numpy as np
import pytest
from threadpoolctl import threadpool_info

from dy3dgs.threads import blas_threads


def blas_thread_counts() -> list[int]:
    np.ones((2, 2)) @ np.ones((2, 2))  # make sure numpy's BLAS is loaded
    return [pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == "blas"]


def test_blas_threads_limits_inside_the_block_and_restores_after():
    before = blas_thread_counts()
    if not before:
        pytest.skip("no BLAS thread pool that threadpoolctl can see")
    with blas_threads(1):
        assert all(n == 1 for n in blas_thread_counts())
    assert blas_thread_counts() == before


def test_run_ahead_yields_in_order_on_its_thread_and_raises_where_the_producer_failed():
    import threading

    from dy3dgs.threads import run_ahead

    def produce():
        for i in range(5):
            yield i, threading.current_thread().name
        raise RuntimeError("frame 5 is unreadable")

    seen = []
    with pytest.raises(RuntimeError, match="frame 5"):
        for item in run_ahead(produce(), 2, "producer-test"):
            seen.append(item)
    assert seen == [(i, "producer-test") for i in range(5)]


def test_run_ahead_stops_its_producer_when_the_consumer_stops():
    import itertools
    import threading

    from dy3dgs.threads import run_ahead

    produced = []
    items = run_ahead((produced.append(i) or i for i in itertools.count()), 2, "producer-stop-test")
    assert next(items) == 0
    items.close()
    assert not any(t.name == "producer-stop-test" for t in threading.enumerate())
    assert len(produced) < 10


def test_run_ahead_refuses_a_depth_below_one():
    from dy3dgs.threads import run_ahead

    with pytest.raises(ValueError, match="depth=0"):
        next(run_ahead(iter([1]), 0, "x"))
