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
