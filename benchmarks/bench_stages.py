"""Every stage beside its floor, from one run: wall time, peak memory, ratio.

    python benchmarks/bench_stages.py --raw raw [--kicks 10000] [--repeat 2]

Each stage runs as the command a user types (a fresh ``python -m pipeline`` process, so
imports count), and so does its floor:

- tables: reading every balance log's datasets with h5py (a fresh process too);
- psp: decoding every TIFF of the campaign's conditions with OpenCV (the per-condition
  figure is this divided by the conditions);
- trajectory --kicks: the target of issue 10 is absolute (10,000 kicks under 10 s on
  2 cores); the floor printed is the compiled kernel alone on the same kicks in one
  process, divided by the cores.

Two context lines follow the table: the fixed cost of a process that imports what every
stage's writer needs (numpy, h5py, xarray, netCDF4), which the read floors do not pay,
and how much faster two local workers run a pure-numpy job than one on this machine (its
parallel capacity, which bounds every stage's gain from ``--workers``).

Peak memory is the largest resident set of the stage's main process (``wait4``); the
workers of a local pool are processes of their own, each below it. The first repeat
warms the page cache and numba's on-disk cache; the best of the repeats is printed.
Nothing is asserted: speed is measured, not tested.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

PY = sys.executable

_H5_FLOOR = """
import sys, h5py
from pathlib import Path
n = 0
for p in sorted(Path(sys.argv[1]).rglob('*.h5')):
    with h5py.File(p, 'r') as f:
        for k in f:
            if isinstance(f[k], h5py.Dataset):
                n += f[k][()].size
"""

_IMPORTS = """
import numpy, h5py, xarray, netCDF4
"""

_PARALLEL = """
import time, numpy as np
from pipeline.parallel import parallel_map
def work(i):
    x = np.random.default_rng(i).normal(size=200_000)
    for _ in range(10):
        x = np.sort(x)
    return float(x[0])
if __name__ == "__main__":
    jobs = list(range(60))
    times = {}
    for workers in (1, 2, 1, 2):
        start = time.perf_counter()
        parallel_map(work, jobs, workers=workers)
        times[workers] = min(times.get(workers, 1e9), time.perf_counter() - start)
    print(times[1] / times[2])
"""

_TIFF_FLOOR = """
import sys, cv2
from pathlib import Path
n = 0
for p in sorted(Path(sys.argv[1]).rglob('*.tif')):
    ok, pages = cv2.imreadmulti(str(p), flags=cv2.IMREAD_UNCHANGED)
    n += sum(page.size for page in pages)
"""

_KERNEL_FLOOR = """
import sys, time
from pipeline.config import KickConfig
from pipeline.io.kick import read_kick_table
from pipeline.stages.trajectory import load_lookup
from pipeline.trajectory.aerodynamics import CoefficientLookup
from pipeline.trajectory.integrator import ensure_compiled, fly_batch, kick_arrays
rows = read_kick_table(sys.argv[2])
_, table = load_lookup(sys.argv[1])
kicks = kick_arrays(rows.columns, len(rows.names), KickConfig())
ensure_compiled()
start = time.perf_counter()
fly_batch(kicks, CoefficientLookup.from_table(table))
print(time.perf_counter() - start)
"""


def timed(command) -> tuple[float, float, str]:
    """Wall seconds, peak RSS [MiB] of the process, and its stdout."""
    start = time.perf_counter()
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    _, status, usage = os.wait4(proc.pid, 0)
    seconds = time.perf_counter() - start
    out = proc.stdout.read()
    proc.stdout.close()
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode not in (0, 1):
        raise SystemExit(f"{' '.join(map(str, command))}: exit {proc.returncode}")
    return seconds, usage.ru_maxrss / 1024.0, out


def best(command, repeat):
    runs = [timed(command) for _ in range(repeat)]
    return min(runs, key=lambda r: r[0])


def write_kicks(path: Path, n: int) -> Path:
    rng = np.random.default_rng(20261215)
    lines = ["name,speed_mps,elevation_deg,azimuth_deg,spin_rev_s,pitch_deg,roll_deg,wind_y_mps"]
    for k in range(n):
        lines.append(
            f"k{k},{25 + rng.normal(0, 2):.4f},{70 + rng.normal(0, 3):.4f},{rng.normal(0, 2):.4f},"
            f"{rng.uniform(0.2, 3):.4f},{70 + rng.normal(0, 3):.4f},{rng.uniform(0, 360):.4f},{rng.normal(0, 1):.4f}"
        )
    path.write_text("\n".join(lines) + "\n")
    return path


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--raw", default="raw")
    parser.add_argument("--kicks", type=int, default=10_000)
    parser.add_argument("--repeat", type=int, default=2)
    args = parser.parse_args()
    raw = Path(args.raw)
    cores = os.cpu_count() or 1
    rows = []
    with tempfile.TemporaryDirectory() as scratch:
        out = Path(scratch) / "out"
        stage = best([PY, "-m", "pipeline", "tables", "--raw", raw, "--out", out, "--no-plots"], args.repeat)
        floor = best([PY, "-c", _H5_FLOOR, raw / "balance"], args.repeat)
        plots = best([PY, "-m", "pipeline", "tables", "--raw", raw, "--out", out], 1)
        n_logs = len(list((raw / "balance").rglob("*.h5")))
        rows.append((f"tables --no-plots ({n_logs} logs)", stage, floor, "h5py read of every log", "2x"))
        rows.append(("tables with figures", plots, stage, "tables --no-plots", "+1.5 s"))
        if (raw / "psp").is_dir():
            n_conditions = len([p for p in (raw / "psp" / "conditions").iterdir() if p.is_dir()])
            stage = best([PY, "-m", "pipeline", "psp", "--raw", raw, "--out", out, "--no-plots"], args.repeat)
            floor = best([PY, "-c", _TIFF_FLOOR, raw / "psp"], args.repeat)
            rows.append((f"psp --no-plots ({n_conditions} conditions)", stage, floor, "OpenCV decode of every TIFF", "2x"))
        table = out / "tables" / "coefficients.nc"
        kicks = write_kicks(Path(scratch) / "kicks.csv", args.kicks)
        stage = best([PY, "-m", "pipeline", "trajectory", "--tables", table, "--kicks", kicks, "--out", out], args.repeat)
        kernel = best([PY, "-c", _KERNEL_FLOOR, table, kicks], 1)
        kernel_s = float(kernel[2].strip().splitlines()[-1]) / cores
        rows.append((f"trajectory --kicks ({args.kicks} kicks)", stage, (kernel_s, kernel[1], ""), f"kernel alone / {cores} cores", "< 10 s"))
        imports = best([PY, "-c", _IMPORTS], args.repeat)
        speedup = float(timed([PY, "-c", _PARALLEL])[2].strip().splitlines()[-1])
    print(f"{'stage':<34} {'time':>8} {'peak':>9}   {'floor':>8} {'ratio':>6}  target  floor is")
    for name, (seconds, peak, _), (floor_s, _, _), what, target in rows:
        print(f"{name:<34} {seconds:7.2f}s {peak:7.0f}MB   {floor_s:7.2f}s {seconds / floor_s:5.1f}x  {target:<7} {what}")
    print(f"fixed cost: a process importing numpy, h5py, xarray and netCDF4 (the writer) takes {imports[0]:.2f} s")
    print(f"this machine: 2 local workers run a pure-numpy job {speedup:.2f}x faster than 1 ({cores} cores)")


if __name__ == "__main__":
    main()
