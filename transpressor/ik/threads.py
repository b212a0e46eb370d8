"""How many of numba's threads a batch solve uses, and running a parallel kernel safely.

The parallel drivers (``prange`` over poses) are bit-identical to the serial ones, so the
thread count changes only the speed. ``numba.set_num_threads`` is thread-local, so callers
in different Python threads (a web server) each keep their own count. numba's fallback
threading layer, ``workqueue`` (used when neither TBB nor OpenMP is installed), is not safe
for concurrent launches from several threads: there, parallel launches are serialised by a
lock. ``omp`` and ``tbb`` launch concurrently.
"""

from __future__ import annotations

import contextlib
import numbers
import threading
from collections.abc import Iterator

import numba

PARALLEL_MIN = 64  # fewer poses than this run on the serial kernel: a launch costs more than it saves
_LAUNCH_LOCK = threading.Lock()


def max_threads() -> int:
    """numba's thread pool size (``NUMBA_NUM_THREADS``, by default the number of cores)."""
    return int(numba.config.NUMBA_NUM_THREADS)


def resolve_threads(threads) -> int:
    """``threads`` as a count in ``1..max_threads()``: ``None`` means all of them.

    Raises ``ValueError`` naming ``threads`` for anything but ``None`` or a positive integer;
    counts above the pool size are capped (the pool cannot grow after numba starts).
    """
    if threads is None:
        return max_threads()
    if isinstance(threads, bool) or not isinstance(threads, numbers.Integral) or threads < 1:
        raise ValueError(f"threads must be a positive integer or None (all cores), got {threads!r}")
    return min(int(threads), max_threads())


def use_parallel(threads: int, n_poses: int) -> bool:
    """Whether ``n_poses`` poses go to the parallel kernel with ``threads`` threads."""
    return threads > 1 and n_poses >= PARALLEL_MIN


def _must_serialise() -> bool:
    try:
        return numba.threading_layer() == "workqueue"
    except ValueError:  # no parallel launch yet: the first one picks the layer, so guard it
        return True


@contextlib.contextmanager
def parallel_launch(threads: int) -> Iterator[None]:
    """Run a parallel kernel on ``threads`` threads (restoring this thread's count after)."""
    lock = _LAUNCH_LOCK if _must_serialise() else contextlib.nullcontext()
    with lock:
        before = numba.get_num_threads()
        numba.set_num_threads(threads)
        try:
            yield
        finally:
            numba.set_num_threads(before)
