"""Rows in chunks on all cores: compiled kernels that release the GIL, run on Python threads.

Why threads and not numba's ``parallel=True``: a ``prange`` kernel is a second compiled copy of
everything it calls, and compiling the IK solver that way took 26 s of a new user's first
build; the serial kernel on threads runs as fast and compiles once. The chunks depend only on
the number of rows, so results do not depend on the number of cores.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

_POOL: ThreadPoolExecutor | None = None


def workers() -> int:
    """Threads to use: ``NUMBA_NUM_THREADS`` (default: the cores), so one setting pins both
    numba's own threads and these (``NUMBA_NUM_THREADS=1``: one core)."""
    import numba

    return max(1, int(numba.config.NUMBA_NUM_THREADS))


def _pool(count: int) -> ThreadPoolExecutor:
    global _POOL
    if _POOL is None or _POOL._max_workers != count:
        if _POOL is not None:
            _POOL.shutdown(wait=True)
        _POOL = ThreadPoolExecutor(max_workers=count, thread_name_prefix="hhm")
    return _POOL


def run_chunks(task: Callable[[int, int], None], n_rows: int, chunk: int) -> None:
    """``task(k0, k1)`` for consecutive chunks of ``chunk`` rows, on :func:`workers` threads
    (in this thread when there is one chunk or one worker). Exceptions propagate."""
    run_ranges(task, list(range(0, n_rows, chunk)), n_rows)


def run_ranges(task: Callable[[int, int], None], starts: list[int], n_rows: int) -> None:
    """``task(k0, k1)`` for the consecutive ranges that begin at ``starts`` (ascending, the
    first 0) and end at the next start or ``n_rows``, as :func:`run_chunks`."""
    ends = [*starts[1:], n_rows]
    count = min(workers(), len(starts))
    if count <= 1:
        for k0, k1 in zip(starts, ends):
            task(k0, k1)
        return
    pool = _pool(count)
    futures = [pool.submit(task, k0, k1) for k0, k1 in zip(starts, ends)]
    for future in futures:
        future.result()
