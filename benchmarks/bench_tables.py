"""Balance stage on a campaign against the time just to read its logs (the I/O floor).

    python benchmarks/bench_tables.py --raw raw [--repeat 3]

Prints seconds; nothing is asserted. Run it on a warm page cache (the first repeat warms it).
"""

from __future__ import annotations

import argparse
import tempfile
import time

from pipeline.io import find_balance_logs, read_balance_log
from pipeline.stages.tables import run_tables


def io_floor(raw) -> float:
    start = time.perf_counter()
    n = 0
    for path in find_balance_logs(raw):
        log = read_balance_log(path)
        n += log.counts.size
    return time.perf_counter() - start, n


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--raw", default="raw")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    floors, stages, stages_plots = [], [], []
    for _ in range(args.repeat):
        seconds, samples = io_floor(args.raw)
        floors.append(seconds)
        with tempfile.TemporaryDirectory() as out:
            start = time.perf_counter()
            run_tables(args.raw, out, plots=False)
            stages.append(time.perf_counter() - start)
            start = time.perf_counter()
            run_tables(args.raw, out, plots=True)
            stages_plots.append(time.perf_counter() - start)
    n_files = len(find_balance_logs(args.raw))
    print(f"campaign: {n_files} logs, {samples / 6:.0f} samples x 6 channels")
    print(f"I/O floor (read every log):      best {min(floors):.2f} s")
    print(f"tables stage, products only:     best {min(stages):.2f} s  ({min(stages) / min(floors):.1f} x the floor)")
    print(f"tables stage, with QA figures:   best {min(stages_plots):.2f} s")


if __name__ == "__main__":
    main()
