"""Scale-out on a real dask.distributed cluster: the same products, byte for byte.

One test uses a ``LocalCluster`` of two worker processes (``--scheduler local``); the
other starts a real ``dask scheduler`` and ``dask worker`` on 127.0.0.1, points the command
line at it, and stops them.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from pipeline.cli import main

KICK = Path(__file__).resolve().parents[1] / "kicks" / "paper-fig10.toml"
PRODUCTS = ("tables/coefficients.nc", "balance/runs.nc")


def _kicks_csv(path: Path, n: int = 60) -> Path:
    rng = np.random.default_rng(11)
    lines = ["name,speed_mps,spin_rev_s,roll_deg,wind_y_mps"]
    lines += [f"k{k},{25 + rng.normal(0, 2):.3f},{rng.uniform(0.2, 3):.3f},{rng.uniform(0, 360):.2f},{rng.normal(0, 1):.3f}" for k in range(n)]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture(scope="module")
def serial(small_full_campaign, tmp_path_factory):
    """The serial products: tables, PSP and a --kicks batch with --workers 1."""
    out = tmp_path_factory.mktemp("serial")
    kicks = _kicks_csv(tmp_path_factory.mktemp("kicks") / "batch.csv")
    assert main(["tables", "--raw", str(small_full_campaign), "--out", str(out), "--no-plots", "--workers", "1"]) == 0
    assert main(["psp", "--raw", str(small_full_campaign), "--out", str(out), "--no-plots", "--workers", "1"]) == 0
    table = out / "tables" / "coefficients.nc"
    assert main(["trajectory", "--tables", str(table), "--kicks", str(kicks), "--out", str(out), "--workers", "1"]) == 0
    return {"out": out, "kicks": kicks, "table": table}


def _same_products(a: Path, b: Path):
    names = [*PRODUCTS, "trajectory/batch.nc", *(f"psp/{p.name}" for p in sorted((a / "psp").glob("*.nc")))]
    assert len(names) > 3
    for name in names:
        assert (b / name).read_bytes() == (a / name).read_bytes(), name


def test_local_cluster_gives_the_serial_products(serial, small_full_campaign, tmp_path):
    out = tmp_path / "out"
    raw, kicks = small_full_campaign, serial["kicks"]
    engine = ["--scheduler", "local", "--workers", "2"]
    assert main(["tables", "--raw", str(raw), "--out", str(out), "--no-plots", *engine]) == 0
    assert main(["psp", "--raw", str(raw), "--out", str(out), "--no-plots", *engine]) == 0
    assert main(["trajectory", "--tables", str(serial["table"]), "--kicks", str(kicks), "--out", str(out), *engine]) == 0
    _same_products(serial["out"], out)


def test_local_process_pool_gives_the_serial_products(serial, small_full_campaign, tmp_path):
    out = tmp_path / "out"
    assert main(["tables", "--raw", str(small_full_campaign), "--out", str(out), "--no-plots", "--workers", "2"]) == 0
    assert main(["psp", "--raw", str(small_full_campaign), "--out", str(out), "--no-plots", "--workers", "2"]) == 0
    assert main(["trajectory", "--tables", str(serial["table"]), "--kicks", str(serial["kicks"]), "--out", str(out), "--workers", "2"]) == 0
    _same_products(serial["out"], out)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _dask(*args) -> subprocess.Popen:
    exe = Path(sys.executable).with_name("dask")
    return subprocess.Popen([str(exe), *args], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)


@pytest.fixture
def real_cluster(tmp_path):
    """A ``dask scheduler`` and a two-process ``dask worker`` on 127.0.0.1, stopped after."""
    from distributed import Client

    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = [_dask("scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard")]
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                with socket.create_connection(("127.0.0.1", port), timeout=1):
                    break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)
        procs.append(_dask("worker", address, "--nworkers", "2", "--nthreads", "1", "--no-dashboard", "--local-directory", str(tmp_path / "dask-worker")))
        with Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=60)
        yield address
    finally:
        for proc in reversed(procs):
            os.killpg(proc.pid, signal.SIGTERM)
        for proc in reversed(procs):
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()


def _cli(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pipeline", *map(str, args)], capture_output=True, text=True, timeout=600)


def test_a_running_scheduler_gives_the_serial_products(serial, small_full_campaign, real_cluster, tmp_path):
    out = tmp_path / "out"
    raw = small_full_campaign
    for args in (
        ["tables", "--raw", raw, "--out", out, "--no-plots", "--scheduler", real_cluster],
        ["psp", "--raw", raw, "--out", out, "--no-plots", "--scheduler", real_cluster],
        ["trajectory", "--tables", serial["table"], "--kicks", serial["kicks"], "--out", out, "--scheduler", real_cluster],
    ):
        done = _cli(*args)
        assert done.returncode == 0, done.stderr
        assert "Traceback" not in done.stderr
    _same_products(serial["out"], out)


def test_an_unreachable_scheduler_is_one_line(serial, tmp_path):
    address = f"tcp://127.0.0.1:{_free_port()}"
    done = _cli("trajectory", "--tables", serial["table"], "--kicks", serial["kicks"], "--out", tmp_path, "--scheduler", address)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"scheduler {address}: cannot connect"), done.stderr
    assert not (tmp_path / "trajectory" / "batch.nc").exists()
