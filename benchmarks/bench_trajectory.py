"""One Fig. 10 flight, and a Monte Carlo batch of kicks on one and on every core.

    python benchmarks/bench_trajectory.py --tables processed/tables/coefficients.nc [--batch 1000]

Prints seconds; nothing is asserted.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

from pipeline.config import KickConfig
from pipeline.stages.trajectory import load_lookup
from pipeline.trajectory.batch import monte_carlo_kicks, simulate_batch
from pipeline.trajectory.flight import simulate_flight


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--tables", default="processed/tables/coefficients.nc")
    parser.add_argument("--batch", type=int, default=1000)
    args = parser.parse_args()
    lookup, _ = load_lookup(args.tables)
    kick = KickConfig()
    times = []
    for _ in range(20):
        start = time.perf_counter()
        result = simulate_flight(kick, lookup)
        times.append(time.perf_counter() - start)
    print(f"one Fig. 10 flight (dense output): median {statistics.median(times) * 1e3:.1f} ms, "
          f"{result.n_rhs} right-hand-side evaluations, hang time {result.hang_time_s:.4f} s")
    kicks = monte_carlo_kicks(kick, args.batch)
    for workers in sorted({1, os.cpu_count() or 1}):
        start = time.perf_counter()
        summaries = simulate_batch(kicks, lookup, workers=workers)
        seconds = time.perf_counter() - start
        failed = sum("error" in s for s in summaries)
        lateral = np.array([s["lateral_deviation_m"] for s in summaries if "error" not in s])
        print(f"batch of {args.batch} kicks on {workers} process(es): {seconds:.2f} s "
              f"({seconds / args.batch * 1e3:.1f} ms a kick), {failed} failed, lateral deviation std {lateral.std():.2f} m")


if __name__ == "__main__":
    main()
