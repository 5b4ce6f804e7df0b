"""The one parallel map of the pipeline: runs, conditions and kicks on every core.

Results come back in the order of the jobs, so a parallel run writes the same products as
a serial one. Worker processes run with one BLAS thread each: the processes already fill
the cores, and oversubscribed BLAS threads made the parallel balance stage slower than the
serial one (benchmarks/).
"""

from __future__ import annotations

import multiprocessing as mp
import os
from typing import Callable, Sequence

from threadpoolctl import threadpool_limits


def _worker_start(initializer, initargs):
    threadpool_limits(1)
    if initializer is not None:
        initializer(*initargs)


def parallel_map(
    function: Callable,
    jobs: Sequence,
    *,
    workers: int | None = None,
    initializer: Callable | None = None,
    initargs: tuple = (),
    min_jobs: int = 8,
    chunksize: int | None = None,
    progress: Callable | None = None,
) -> list:
    """``[function(job) for job in jobs]``, on ``workers`` processes when worth it.

    Parameters
    ----------
    function : callable
        A module-level function (picklable) of one job.
    jobs : sequence
    workers : int, optional, keyword-only
        Processes (default: every core). 1, or fewer than ``min_jobs`` jobs, runs in this
        process, with ``initializer`` called here first.
    initializer, initargs
        Called once in each worker (and in this process on the serial path).
    chunksize : int, optional
        Jobs per task sent to a worker (default: about eight tasks per worker).
    progress : callable, optional
        ``progress(iterable, total=n)`` wraps the results as they arrive (e.g. tqdm).
    """
    workers = workers or os.cpu_count() or 1
    wrap = progress or (lambda iterable, total=None: iterable)
    if workers == 1 or len(jobs) < min_jobs:
        if initializer is not None:
            initializer(*initargs)
        return [function(job) for job in wrap(jobs, total=len(jobs))]
    # Fork is cheapest. A process that runs other threads must not fork (the child can
    # deadlock on a lock one of them held): watch, whose file-system observer is a thread,
    # reduces with workers=1.
    context = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")
    chunk = chunksize or max(1, len(jobs) // (workers * 8))
    with context.Pool(workers, initializer=_worker_start, initargs=(initializer, initargs)) as pool:
        return list(wrap(pool.imap(function, jobs, chunksize=chunk), total=len(jobs)))
