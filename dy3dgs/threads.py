"""Threads: work computed ahead on the second core, and the thread pools of the numerical libraries.

`run_ahead` produces the items of an iterator on a background thread, a bounded queue ahead of its consumer (the
frame reader, `dy3dgs.data.base.readable_frames`).

numpy's BLAS (OpenBLAS) starts one thread per core for every matrix product. The tracker's products are small
(bundle adjustment's Schur complement is at most ~50 x 50, its per-point blocks 3 x 3), so the threads cost more
in start-up and hand-over than they give, and with another process or the mapper's thread on the same cores they
wait on each other. `python -m dy3dgs.threads` times one local bundle adjustment (7 keyframes, 600 points, 10
iterations) both ways; on the 2-core machine under load it took 2.6-3.5 s with OpenBLAS's two threads and
0.45-0.95 s with one. torch (the mapper) keeps its own setting (`mapping.torch_threads`).
"""

from __future__ import annotations

from contextlib import contextmanager
from typing import Iterable, Iterator, TypeVar

T = TypeVar("T")


def run_ahead(items: Iterable[T], depth: int, name: str) -> Iterator[T]:
    """The items of `items`, in order, produced by a background thread named `name` up to `depth` items ahead
    (depth >= 1). Work that releases the GIL (image decoding, OpenCV) then overlaps the consumer's on a second
    core. An exception of the producer is raised here, after the items before it; a consumer that stops early
    (close(), or an exception of its own) tells the producer to stop, and it stops at its next item."""
    import queue
    import threading

    if depth < 1:
        raise ValueError(f"run_ahead depth={depth} must be >= 1")
    ahead: queue.Queue = queue.Queue(maxsize=depth)
    stop = threading.Event()
    done = object()

    def put(item) -> bool:
        while not stop.is_set():
            try:
                ahead.put(item, timeout=0.1)
                return True
            except queue.Full:
                continue
        return False

    def producer() -> None:
        try:
            for item in items:
                if not put((item,)):
                    return
        except BaseException as exc:  # noqa: BLE001 - handed to the consumer, raised there
            put(exc)
            return
        put(done)

    thread = threading.Thread(target=producer, name=name, daemon=True)
    thread.start()
    try:
        while True:
            item = ahead.get()
            if item is done:
                return
            if isinstance(item, BaseException):
                raise item
            yield item[0]
    finally:
        stop.set()
        thread.join(timeout=5)


@contextmanager
def blas_threads(limit: int = 1) -> Iterator[None]:
    """Within the block numpy's BLAS uses at most `limit` threads (threadpoolctl; a no-op where it finds none)."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=limit, user_api="blas"):
        yield


def _bundle_adjustment_seconds(repeats: int = 3) -> list[float]:
    """Wall seconds of one local bundle adjustment on a fixed random problem, `repeats` times."""
    import time

    import numpy as np

    from dy3dgs.geometry import invert, se3_exp
    from dy3dgs.tracking.bundle_adjustment import local_bundle_adjustment

    rng = np.random.default_rng(0)
    K = np.array([[270.0, 0, 160], [0, 270.0, 120], [0, 0, 1]])
    points = rng.uniform([-2, -1.5, 2], [2, 1.5, 5], (1500, 3))
    poses = {f: invert(se3_exp(np.r_[0.05 * f, 0, 0.01 * f, 0, 0.01 * f, 0])) for f in range(7)}
    observations = {}
    for f, T_wc in poses.items():
        T_cw = invert(T_wc)
        Y = points @ T_cw[:3, :3].T + T_cw[:3, 3]
        uv = Y[:, :2] / Y[:, 2:] * 270 + [160, 120]
        ids = np.flatnonzero(rng.random(len(points)) < 0.7)
        observations[f] = (ids, uv[ids] + rng.normal(0, 0.5, (len(ids), 2)))
    noisy = points + rng.normal(0, 0.02, points.shape)
    start = {f: T @ se3_exp(rng.normal(0, 0.003, 6)) for f, T in poses.items()}
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        local_bundle_adjustment(start, observations, noisy, K, fixed={0, 1, 2}, max_points=600, max_nfev=10)
        times.append(time.perf_counter() - t0)
    return times


if __name__ == "__main__":
    default = _bundle_adjustment_seconds()
    with blas_threads(1):
        single = _bundle_adjustment_seconds()
    print(f"local bundle adjustment: BLAS default threads {min(default) * 1e3:.0f} ms, "
          f"one thread {min(single) * 1e3:.0f} ms (best of {len(single)})")
