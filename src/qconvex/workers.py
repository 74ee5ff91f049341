"""Worker processes of sweeps and comparisons: one BLAS thread each, prompt stop.

The designs are small dense problems: a multi-threaded BLAS in each of several
worker processes only makes them contend for the cores (measured with
``benchmarks/socp_speed.py`` beside a second job on a 2-core machine, n = 8: median
214 ms with the default BLAS threads, 100 ms with one).  The pools of
:mod:`qconvex.sweep` and :mod:`qconvex.compare` therefore start their workers with
:func:`limit_worker_threads` (threadpoolctl), and Dask workers run each job under
:func:`single_blas_thread`.  After an interrupt, :func:`stop_pool` ends the workers
at once instead of waiting for their running designs.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import signal
from typing import Iterator

__all__ = ["WORKER_BLAS_THREADS", "limit_worker_threads", "single_blas_thread", "stop_pool",
           "worker_pool"]

#: BLAS threads per worker process.
WORKER_BLAS_THREADS = 1
#: Seconds to wait for a terminated worker process to exit.
STOP_TIMEOUT = 5.0


def limit_worker_threads() -> None:
    """Initializer of a local worker process: BLAS on one thread, SIGINT to the parent.

    The parent handles an interrupt (and stops the pool); the worker ignores SIGINT
    so that a Ctrl-C prints no traceback per worker.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - threadpoolctl is a dependency
        return
    threadpool_limits(limits=WORKER_BLAS_THREADS)


@contextlib.contextmanager
def single_blas_thread() -> Iterator[None]:
    """BLAS limited to one thread inside the block (for jobs on Dask workers)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover
        yield
        return
    with threadpool_limits(limits=WORKER_BLAS_THREADS):
        yield


def worker_pool(max_workers: int) -> concurrent.futures.ProcessPoolExecutor:
    """A process pool whose workers run :func:`limit_worker_threads` first."""
    return concurrent.futures.ProcessPoolExecutor(max_workers=max_workers,
                                                  initializer=limit_worker_threads)


def stop_pool(pool: concurrent.futures.ProcessPoolExecutor) -> None:
    """Cancel a pool's pending jobs and end its workers now (after an interrupt)."""
    processes = list((getattr(pool, "_processes", None) or {}).values())  # shutdown forgets them
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.terminate()
    for process in processes:
        process.join(timeout=STOP_TIMEOUT)
