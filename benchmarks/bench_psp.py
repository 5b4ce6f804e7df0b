"""PSP: one condition against the time just to read its TIFFs, and a large streamed stack.

    python benchmarks/bench_psp.py --raw raw [--large-frames 100 --large-size 2048]

Prints seconds and memory; nothing is asserted.
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from pipeline.io.psp import find_conditions, mean_stack, read_condition_meta, read_frame
from pipeline.io.raw_writers import write_tiff16
from pipeline.stages.psp import run_psp


def _rss_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--raw", default="raw")
    parser.add_argument("--large-frames", type=int, default=100)
    parser.add_argument("--large-size", type=int, default=2048)
    args = parser.parse_args()
    folders = find_conditions(args.raw)
    frames = [p for f in folders for kind, paths in read_condition_meta(f).frames.items() for p in paths]
    start = time.perf_counter()
    for path in frames:
        read_frame(path)
    floor = time.perf_counter() - start
    with tempfile.TemporaryDirectory() as out:
        run_psp(args.raw, out, plots=False)  # warm
        start = time.perf_counter()
        run_psp(args.raw, out, plots=False)
        stage = time.perf_counter() - start
    n = len(folders)
    print(
        f"{n} conditions, {len(frames)} frames: read floor {floor:.2f} s ({floor / n:.2f} s a condition), "
        f"stage {stage:.2f} s ({stage / n:.2f} s a condition, {stage / floor:.1f} x the floor)"
    )
    with tempfile.TemporaryDirectory() as tmp:
        rng = np.random.default_rng(20261214)
        base = rng.integers(1000, 40000, (args.large_size, args.large_size), dtype=np.uint16)
        paths = []
        for k in range(args.large_frames):
            paths.append(write_tiff16(Path(tmp) / f"off_{k:03d}.tif", base))
        before = _rss_mb()
        start = time.perf_counter()
        stack = mean_stack(paths)
        seconds = time.perf_counter() - start
        size_gb = args.large_frames * args.large_size**2 * 2 / 1e9
        print(
            f"large stack {args.large_frames} x {args.large_size}^2 ({size_gb:.2f} GB of uint16): streamed mean in {seconds:.2f} s, "
            f"peak RSS {max(_rss_mb(), before):.0f} MB (the stack itself would be {size_gb * 1e3:.0f} MB as uint16, "
            f"{size_gb * 4e3:.0f} MB as float64); mean {stack.mean.mean():.1f}"
        )
        # The same frames as one multi-page TIFF (off.tif), averaged in a fresh process so
        # its peak memory is the stack reader's alone.
        import cv2

        stack_path = Path(tmp) / "off.tif"
        assert cv2.imwritemulti(str(stack_path), [base] * args.large_frames)
        code = (
            "import resource, time; from pipeline.io.psp import StackPage, mean_stack, stack_length; "
            f"p = {str(stack_path)!r}; t = time.perf_counter(); "
            "m = mean_stack([StackPage(__import__('pathlib').Path(p), k) for k in range(stack_length(p))]); "
            "print(f'{time.perf_counter() - t:.2f} {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} {m.count}')"
        )
        seconds, peak, count = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
        print(
            f"multi-page stack off.tif ({count} pages, {stack_path.stat().st_size / 1e9:.2f} GB): streamed mean in {seconds} s, "
            f"peak RSS of that process {peak} MB"
        )


if __name__ == "__main__":
    main()
