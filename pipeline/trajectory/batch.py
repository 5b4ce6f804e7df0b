"""Many kicks at once, on every core: Monte Carlo batches and the spin sweep."""

from __future__ import annotations

import dataclasses
from typing import Iterable, Sequence

import numpy as np

from ..config import KickConfig
from ..parallel import parallel_map
from .aerodynamics import CoefficientLookup
from .flight import FlightError, flight_summary, simulate_flight

_WORKER_LOOKUP: CoefficientLookup | None = None


def _init_worker(lookup):
    global _WORKER_LOOKUP
    _WORKER_LOOKUP = lookup


def _one(kick: KickConfig):
    try:
        return flight_summary(simulate_flight(kick, _WORKER_LOOKUP, dense=False))
    except FlightError as exc:
        return {"name": kick.name, "error": str(exc)}


def simulate_batch(kicks: Sequence[KickConfig], lookup: CoefficientLookup, *, workers: int | None = None, progress=None):
    """Summaries (:func:`flight_summary`) of many kicks, in order, on ``workers`` processes.

    A kick that fails gives ``{"name", "error"}`` instead of a summary.
    """
    return parallel_map(_one, kicks, workers=workers, initializer=_init_worker, initargs=(lookup,), min_jobs=4, progress=progress)


def with_initial(kick: KickConfig, name: str | None = None, **initial) -> KickConfig:
    """A copy of ``kick`` with some ``[initial]`` values replaced."""
    return dataclasses.replace(kick, name=name or kick.name, initial=dataclasses.replace(kick.initial, **initial))


def spin_sweep_kicks(base: KickConfig, spins_rev_s: Iterable[float], rolls_deg: Iterable[float]):
    """The kicks of a sweep of spin rate x initial roll angle, everything else as ``base``."""
    kicks, grid = [], []
    for spin in spins_rev_s:
        for roll in rolls_deg:
            kicks.append(with_initial(base, f"{base.name}-spin{spin:g}-roll{roll:g}", spin_rev_s=float(spin), roll_deg=float(roll)))
            grid.append((float(spin), float(roll)))
    return kicks, grid


def monte_carlo_kicks(base: KickConfig, n: int, *, seed: int = 20261214):
    """``n`` kicks scattered about ``base``: speed +-2 m/s, spin 0.2-3 rev/s, any roll."""
    rng = np.random.default_rng(seed)
    ini = base.initial
    return [
        with_initial(
            base,
            f"{base.name}-mc{k:04d}",
            speed_mps=float(ini.speed_mps + rng.normal(0.0, 2.0)),
            spin_rev_s=float(rng.uniform(0.2, 3.0)),
            roll_deg=float(rng.uniform(0.0, 360.0)),
        )
        for k in range(n)
    ]
