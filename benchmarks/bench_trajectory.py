"""Why the batch integrator is compiled: one kick by ``solve_ivp`` against the numba kernel.

    python benchmarks/bench_trajectory.py --tables processed/tables/coefficients.nc [--batch 2000]

Prints, from one run: the single-kick path (``solve_ivp``, Python right-hand side) per kick
and per right-hand side, the compiled kernel on a batch per kick, and the batch on every
core through the parallel map. Nothing is asserted.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

from pipeline.config import KickConfig
from pipeline.stages.trajectory import load_lookup
from pipeline.trajectory.aerodynamics import CoefficientLookup
from pipeline.trajectory.batch import fly_kicks
from pipeline.trajectory.flight import simulate_flight
from pipeline.trajectory.integrator import ensure_compiled, fly_batch, kick_arrays


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tables", default="processed/tables/coefficients.nc")
    parser.add_argument("--batch", type=int, default=2000)
    args = parser.parse_args()
    lookup, table = load_lookup(args.tables)
    grid = CoefficientLookup.from_table(table)
    kick = KickConfig()
    times = []
    for _ in range(5):
        start = time.perf_counter()
        result = simulate_flight(kick, lookup, dense=False)
        times.append(time.perf_counter() - start)
    single = statistics.median(times)
    print(f"solve_ivp, one Fig. 10 kick:  {single * 1e3:7.1f} ms a kick, {single / result.n_rhs * 1e6:6.1f} us a right-hand side ({result.n_rhs} evaluations)")
    rng = np.random.default_rng(20261215)
    n = args.batch
    kicks = kick_arrays({"speed_mps": 25 + rng.normal(0, 2, n), "spin_rev_s": rng.uniform(0.2, 3, n), "roll_deg": rng.uniform(0, 360, n)}, n, kick)
    start = time.perf_counter()
    ensure_compiled()
    print(f"numba kernel, load or compile: {time.perf_counter() - start:7.2f} s")
    start = time.perf_counter()
    outcome = fly_batch(kicks, grid)
    kernel = time.perf_counter() - start
    print(
        f"numba kernel, {n} kicks:    {kernel / n * 1e3:7.3f} ms a kick ({single / (kernel / n):.0f}x the solve_ivp path), {int((outcome.status != 0).sum())} not landed"
    )
    cores = os.cpu_count() or 1
    start = time.perf_counter()
    fly_kicks(kicks, grid, workers=cores)
    pooled = time.perf_counter() - start
    print(f"parallel map on {cores} cores:   {pooled:7.2f} s for {n} kicks ({kernel / pooled:.1f}x one core)")


if __name__ == "__main__":
    main()
