"""Worker processes of sweeps and comparisons: safe start, one BLAS thread each, prompt stop.

Workers are started by a fork server (``multiprocessing`` "forkserver", with
qconvex preloaded, so a worker starts in milliseconds), never forked from the
caller: a process that has run an LMI design holds solver threads that a forked
child inherits in a locked state (measured: a pool forked after one ``method="lmi"``
design in the parent hung on its first LMI job in every run tried).  The jobs are sent
with cloudpickle, so problem factories defined in a notebook or a script's
``__main__`` reach the workers by value, and the workers do not re-run the caller's
script (as multiprocessing's spawn and fork server otherwise do to rebuild
``__main__``): a script needs no ``if __name__ == "__main__":`` guard, though one
does no harm.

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
import multiprocessing
import os
import signal
import sys
from typing import Any, Callable, Iterator, Sequence

from .errors import InvalidOptionError

__all__ = ["WORKER_BLAS_THREADS", "START_METHOD", "limit_worker_threads", "single_blas_thread",
           "stop_pool", "worker_count", "worker_pool", "submit", "run_in_pool"]

#: How worker processes start ("spawn" where there is no fork server).
START_METHOD = "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"
#: Modules the fork server imports once, so that every worker starts with them.
PRELOAD = ["qconvex", "qconvex.sweep", "qconvex.compare"]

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


def worker_count(max_workers: int | None) -> int:
    """The number of worker processes for ``max_workers``: all cores when None.

    Raises
    ------
    InvalidOptionError
        If ``max_workers`` is not an integer of at least 1.
    """
    if max_workers is None:
        return os.cpu_count() or 1
    if isinstance(max_workers, bool) or not isinstance(max_workers, int) or max_workers < 1:
        raise InvalidOptionError(f"max_workers must be an integer >= 1 (or None for every "
                                 f"core), got {max_workers!r}")
    return max_workers


def worker_pool(max_workers: int) -> concurrent.futures.ProcessPoolExecutor:
    """A process pool started by the fork server, whose workers run
    :func:`limit_worker_threads` first; give it jobs with :func:`submit`."""
    context = multiprocessing.get_context(START_METHOD)
    if START_METHOD == "forkserver":
        context.set_forkserver_preload(PRELOAD)
    return concurrent.futures.ProcessPoolExecutor(max_workers=max_workers, mp_context=context,
                                                  initializer=limit_worker_threads)


def submit(pool: concurrent.futures.ProcessPoolExecutor, function: Callable[[Any], Any],
           argument: Any) -> concurrent.futures.Future:
    """``pool.submit(function, argument)`` with both sent by cloudpickle (by value
    when they are defined in ``__main__`` or a notebook)."""
    import cloudpickle

    payload = cloudpickle.dumps((function, argument))
    with _main_not_rerun():  # a worker (and the fork server) may start here
        return pool.submit(_call_pickled, payload)


def run_in_pool(function: Callable[[Any], Any], jobs: Sequence[Any], max_workers: int,
                finished: Callable[[int, Any], None]) -> None:
    """Run ``function(job)`` for every job in a :func:`worker_pool`, submitted in order,
    and call ``finished(position in jobs, result)`` here as each one completes.

    Any exception, from a job or from ``finished`` (a KeyboardInterrupt too), stops the
    pool at once (:func:`stop_pool`) and is raised again; otherwise the pool is shut
    down after the last job.
    """
    pool = worker_pool(max_workers)
    try:
        futures = {submit(pool, function, job): position for position, job in enumerate(jobs)}
        for future in concurrent.futures.as_completed(futures):
            finished(futures[future], future.result())
    except BaseException:
        stop_pool(pool)
        raise
    pool.shutdown(wait=True)


@contextlib.contextmanager
def _main_not_rerun() -> Iterator[None]:
    """Hide where ``__main__`` came from while processes start, so that they do not
    import the caller's script again (the jobs need nothing from it: cloudpickle)."""
    main = sys.modules.get("__main__")
    if main is None:
        yield
        return
    saved = {name: main.__dict__[name] for name in ("__file__", "__spec__") if name in main.__dict__}
    main.__dict__.pop("__file__", None)
    main.__dict__["__spec__"] = None
    try:
        yield
    finally:
        main.__dict__.pop("__spec__", None)
        main.__dict__.update(saved)


def _call_pickled(payload: bytes) -> Any:
    import cloudpickle

    function, argument = cloudpickle.loads(payload)
    return function(argument)


def stop_pool(pool: concurrent.futures.ProcessPoolExecutor) -> None:
    """Cancel a pool's pending jobs and end its workers now (after an interrupt)."""
    processes = list((getattr(pool, "_processes", None) or {}).values())  # shutdown forgets them
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.terminate()
    for process in processes:
        process.join(timeout=STOP_TIMEOUT)
    # the pool's manager thread closes its wake-up pipe when it sees the workers gone;
    # the interpreter's exit hook would then write to the closed pipe ("Exception
    # ignored ... Bad file descriptor" after a Ctrl-C), so the thread is waited for and
    # forgotten by that hook
    manager = getattr(pool, "_executor_manager_thread", None)
    if manager is not None:
        manager.join(timeout=STOP_TIMEOUT)
        if not manager.is_alive():
            getattr(concurrent.futures.process, "_threads_wakeups", {}).pop(manager, None)
