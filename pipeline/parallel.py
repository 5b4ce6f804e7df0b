"""The one parallel map of the pipeline: runs, conditions and blocks of kicks.

Three engines, one contract: ``[function(job) for job in jobs]``, results in the order of
the jobs, so a parallel run writes the same products, byte for byte, as a serial one (the
products are written by the calling process, never by a worker).

- serial, in this process (``workers=1``, or too few jobs to be worth a pool);
- a local pool of forked processes (``workers=N``, the default on every core);
- a ``dask.distributed`` cluster (``scheduler=ADDRESS`` of a running scheduler, or
  ``scheduler="local"`` for a ``LocalCluster`` of ``workers`` processes on this machine).

Every job runs with one BLAS thread: the processes already fill the cores, and
oversubscribed BLAS threads made the parallel balance stage slower than the serial one
(benchmarks/). The workers of a cluster read the campaign's files themselves, so they must
see the raw folder at the same path (a shared file system).
"""

from __future__ import annotations

import atexit
import logging
import multiprocessing as mp
import os
from collections.abc import Callable, Sequence
from functools import partial

from threadpoolctl import threadpool_limits

from .errors import PipelineError

#: ``scheduler=`` value that starts a ``dask.distributed.LocalCluster`` on this machine.
LOCAL_CLUSTER = "local"


class SchedulerError(PipelineError):
    """The dask scheduler cannot be reached, or the cluster lost the work."""

    def __init__(self, address: str, reason: str):
        self.address, self.reason = address, reason
        super().__init__(f"scheduler {address}: {reason}")

    def __reduce__(self):
        return (type(self), (self.address, self.reason))


def _worker_start():
    threadpool_limits(1)


def _one_thread(function, job):
    with threadpool_limits(1):
        return function(job)


_CLIENTS: dict = {}


def _client(scheduler: str, workers: int | None):
    """A ``distributed.Client`` for ``scheduler``, made once per process and reused."""
    key = (scheduler, workers if scheduler == LOCAL_CLUSTER else None)
    if key in _CLIENTS:
        return _CLIENTS[key]
    from distributed import Client, LocalCluster

    for name in ("distributed", "tornado", "bokeh"):
        logging.getLogger(name).setLevel(logging.ERROR)
    try:
        if scheduler == LOCAL_CLUSTER:
            cluster = LocalCluster(
                n_workers=workers or os.cpu_count() or 1,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                silence_logs=logging.ERROR,
            )
            client = Client(cluster)
        else:
            cluster = None
            client = Client(scheduler, timeout="10s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise SchedulerError(scheduler, f"cannot connect ({exc})") from None
    _CLIENTS[key] = client

    def close():
        client.close()
        if cluster is not None:
            cluster.close()

    atexit.register(close)
    return client


def parallel_map(
    function: Callable,
    jobs: Sequence,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    min_jobs: int = 8,
    chunksize: int | None = None,
    progress: Callable | None = None,
) -> list:
    """``[function(job) for job in jobs]`` on the engine asked for.

    Parameters
    ----------
    function : callable
        A module-level function (picklable) of one job; it reads its own files.
    jobs : sequence
    workers : int, optional, keyword-only
        Local processes (default: every core); 1 runs in this process. With
        ``scheduler="local"``, the workers of the ``LocalCluster``.
    scheduler : str, optional, keyword-only
        Address of a running ``dask.distributed`` scheduler (``tcp://host:8786``), or
        ``"local"``. Each job is one task.
    min_jobs : int, keyword-only
        Fewer jobs than this run in this process (local pool only).
    chunksize : int, optional, keyword-only
        Jobs per message to a local worker (default: about eight per worker).
    progress : callable, optional, keyword-only
        ``progress(iterable, total=n)`` wraps the results as they arrive (e.g. tqdm).

    Raises
    ------
    SchedulerError
        The scheduler cannot be reached, or a worker died under the work.
    """
    wrap = progress or (lambda iterable, total=None: iterable)
    if scheduler:
        return _dask_map(function, jobs, scheduler, workers, wrap)
    workers = workers or os.cpu_count() or 1
    if workers == 1 or len(jobs) < min_jobs:
        return [function(job) for job in wrap(jobs, total=len(jobs))]
    # Fork is cheapest. A process that runs other threads must not fork (the child can
    # deadlock on a lock one of them held): watch, whose file-system observer is a thread,
    # reduces with workers=1.
    context = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")
    chunk = chunksize or max(1, len(jobs) // (workers * 8))
    with context.Pool(workers, initializer=_worker_start) as pool:
        return list(wrap(pool.imap(function, jobs, chunksize=chunk), total=len(jobs)))


def _dask_map(function, jobs, scheduler, workers, wrap):
    from distributed import as_completed

    if not jobs:
        return []
    client = _client(scheduler, workers)
    try:
        futures = client.map(partial(_one_thread, function), list(jobs), pure=False)
        for _ in wrap(as_completed(futures), total=len(futures)):
            pass
        return client.gather(futures)
    except PipelineError:
        raise
    except (OSError, TimeoutError) as exc:
        raise SchedulerError(scheduler, f"the cluster lost the work ({exc})") from None
    except Exception as exc:  # noqa: BLE001 - distributed's own failures (KilledWorker, ...)
        if type(exc).__module__.startswith("distributed"):
            raise SchedulerError(scheduler, f"the cluster lost the work ({type(exc).__name__}: {exc})") from None
        raise
