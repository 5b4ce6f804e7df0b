"""Many kicks at once: blocks of kicks on the one parallel map, and the spin sweep.

A batch is split into blocks of kicks; each block is one job of
:func:`pipeline.parallel.parallel_map` (a local process or a dask task) that runs the
compiled kernel of :mod:`pipeline.trajectory.integrator` over its kicks. Each kick's
flight depends on nothing but its own row, so the outcomes are the same, bit for bit,
whatever the blocks, the engine or the number of workers.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from ..config import KickConfig
from ..parallel import parallel_map
from .aerodynamics import CoefficientLookup
from .integrator import DEFAULT_TOLERANCE, BatchOutcome, KickArrays, ensure_compiled, fly_batch, kick_arrays

#: Kicks per job: large enough that a job's overhead (a process message or a dask task,
#: about a millisecond) is small beside its ~0.5 ms a kick, small enough to fill the cores.
MAX_BLOCK = 1000


@dataclass(frozen=True)
class KickBlock:
    """One job: some kicks, the tables they use (re-indexed), the integrator settings."""

    kicks: KickArrays
    grid: CoefficientLookup
    table: np.ndarray
    rtol: float
    atol: float
    max_time_s: float


def _fly_block(block: KickBlock) -> BatchOutcome:
    return fly_batch(block.kicks, block.grid, table=block.table, rtol=block.rtol, atol=block.atol, max_time_s=block.max_time_s)


def kick_blocks(kicks: KickArrays, grid: CoefficientLookup, *, table=None, n_blocks: int, rtol: float, atol: float, max_time_s: float) -> list[KickBlock]:
    """Split a batch into about ``n_blocks`` jobs of at most :data:`MAX_BLOCK` kicks."""
    n = kicks.n
    table = np.zeros(n, dtype=np.int64) if table is None else np.asarray(table, dtype=np.int64)
    size = max(1, min(MAX_BLOCK, -(-n // max(1, n_blocks))))
    blocks = []
    for start in range(0, n, size):
        index = slice(start, min(n, start + size))
        used, local = np.unique(table[index], return_inverse=True)
        blocks.append(KickBlock(kicks.take(index), grid.subset(used), local.astype(np.int64), rtol, atol, max_time_s))
    return blocks


def fly_kicks(
    kicks: KickArrays,
    grid: CoefficientLookup,
    *,
    table=None,
    rtol: float = DEFAULT_TOLERANCE,
    atol: float = DEFAULT_TOLERANCE,
    max_time_s: float = 30.0,
    workers: int | None = None,
    scheduler: str | None = None,
    progress=None,
) -> BatchOutcome:
    """Fly a batch of kicks in blocks on the parallel map (see :func:`fly_batch`).

    Parameters
    ----------
    kicks : KickArrays
    grid : CoefficientLookup
    table : (n,) array of int, optional, keyword-only
        The table of each kick (default the first).
    rtol, atol, max_time_s : float, keyword-only
        As :func:`pipeline.trajectory.integrator.fly_batch`.
    workers, scheduler : keyword-only
        As :func:`pipeline.parallel.parallel_map`.
    progress : callable, optional, keyword-only
        Wraps the blocks as they finish (tqdm).
    """
    n_workers = workers or os.cpu_count() or 1
    n_blocks = 1 if (n_workers == 1 and not scheduler) else 4 * n_workers
    blocks = kick_blocks(kicks, grid, table=table, n_blocks=n_blocks, rtol=rtol, atol=atol, max_time_s=max_time_s)
    if not scheduler:
        ensure_compiled()  # once here, before the pool forks, not once per worker
    outcomes = parallel_map(_fly_block, blocks, workers=workers, scheduler=scheduler, min_jobs=2, chunksize=1, progress=progress)
    if not outcomes:
        return fly_batch(kicks, grid, max_time_s=max_time_s)
    return BatchOutcome.concatenate(outcomes)


def with_initial(kick: KickConfig, name: str | None = None, **initial) -> KickConfig:
    """A copy of ``kick`` with some ``[initial]`` values replaced."""
    return dataclasses.replace(kick, name=name or kick.name, initial=dataclasses.replace(kick.initial, **initial))


def spin_sweep_arrays(base: KickConfig, spins_rev_s: Iterable[float], rolls_deg: Iterable[float]) -> KickArrays:
    """The kicks of a sweep of spin rate x initial roll angle (spin-major), else as ``base``."""
    spin, roll = np.meshgrid(np.asarray(list(spins_rev_s), dtype=float), np.asarray(list(rolls_deg), dtype=float), indexing="ij")
    return kick_arrays({"spin_rev_s": spin.ravel(), "roll_deg": roll.ravel()}, spin.size, base)
