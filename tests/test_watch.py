"""Live reduction (issue 14): a writer process plays the tunnel, ``watch`` runs in another.

The test writes the virtual tunnel's runs into an empty campaign one by one, in
acquisition order (one wind-on before its wind-off, one corrupted file), while
``python -m pipeline watch`` runs as a separate process, and asserts that each attitude is
in the table within a few seconds of its wind-on file, that the bad file is reported while
the watch goes on, that SIGTERM ends it cleanly, that the final products are byte for byte
those of a batch run, and that a restart reduces nothing twice.
"""

from __future__ import annotations

import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
import xarray as xr

from pipeline.cli import main
from pipeline.io.atomic import is_temporary
from pipeline.virtual_tunnel import DEMO_CONDITIONS, BalanceDemoSettings, PspDemoSettings, write_demo_campaign

pytestmark = pytest.mark.slow

TINY = BalanceDemoSettings(
    alpha_deg=(0.0, 45.0, 90.0), sigma_deg=(0.0, 90.0, 180.0, 270.0), wind_on_s=3.0, wind_off_s=2.0, no_load_s=2.0, settle_s=5.0, seed=20261217
)
PSP = PspDemoSettings(conditions=tuple(c for c in DEMO_CONDITIONS if c.id == "a90_s60"), frames=3, dark_frames=1, taps=6)
#: A wind-on run whose wind-off is written after it (it must wait, then be reduced).
EARLY_WIND_ON, LATE_WIND_OFF = "0013", "0012"
#: The most a run may take to reach the table after its file lands: 0.5 s to settle, a
#: scan, the reduction; generous for a loaded CI machine.
LATENCY_LIMIT_S = 20.0


def _attitude(path: Path):
    with h5py.File(path, "r") as handle:
        return handle.attrs["kind"], float(handle.attrs["alpha_deg"]), float(handle.attrs["sigma_deg"])


def _value(out: Path, alpha: float, sigma: float) -> float:
    try:
        with xr.open_dataset(out / "tables" / "coefficients.nc") as table:
            return float(table["CD"].sel(alpha=alpha, sigma=sigma))
    except (OSError, KeyError, ValueError, FileNotFoundError):
        return float("nan")


def _wait(predicate, limit_s) -> float:
    start = time.monotonic()
    while time.monotonic() - start < limit_s:
        if predicate():
            return time.monotonic() - start
        time.sleep(0.1)
    return float("inf")


def _watch(raw: Path, out: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "pipeline", "watch", "--raw", str(raw), "--out", str(out), "--settle", "0.5", "--poll-interval", "0.25", "--no-plots"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    """Play the entry once; every test below reads what happened."""
    root = tmp_path_factory.mktemp("watch")
    source = root / "source"
    write_demo_campaign(source, TINY, psp=PSP)
    live, out = root / "live", root / "out"
    (live / "balance" / "runs").mkdir(parents=True)
    shutil.copy(source / "campaign.toml", live / "campaign.toml")
    for name in ("calibration.toml", "loadings.csv"):
        shutil.copy(source / "balance" / name, live / "balance" / name)
    logs = sorted((source / "balance" / "runs").glob("*.h5"))
    order = [p for p in logs if p.stem != LATE_WIND_OFF]
    order.insert(order.index(source / "balance" / "runs" / f"{EARLY_WIND_ON}.h5") + 1, source / "balance" / "runs" / f"{LATE_WIND_OFF}.h5")
    watcher = _watch(live, out)
    latencies, waited = {}, False
    try:
        for path in order:
            target = live / "balance" / "runs" / path.name
            shutil.copy(path, target.with_suffix(".partial"))  # the acquisition program's own atomic rename
            target.with_suffix(".partial").rename(target)
            kind, alpha, sigma = _attitude(path)
            if path.stem == EARLY_WIND_ON:
                waited = (
                    _wait(
                        lambda: "has not been acquired yet" in (out / "qa" / "index.html").read_text() if (out / "qa" / "index.html").exists() else False,
                        LATENCY_LIMIT_S,
                    )
                    < LATENCY_LIMIT_S
                )
                continue
            if kind == "wind_on" or path.stem == LATE_WIND_OFF:
                latencies[path.stem] = _wait(lambda alpha=alpha, sigma=sigma: np.isfinite(_value(out, alpha, sigma)), LATENCY_LIMIT_S)
            if path.stem == "0015":  # a corrupted file in the middle of the entry
                (live / "balance" / "runs" / "0099.h5").write_bytes(b"\x89HDF\r\n\x1a\n truncated by a crash")
        shutil.copytree(source / "psp", live / "psp")
        psp_latency = _wait(lambda: (out / "psp" / "a90_s60.nc").exists(), 60.0)
        time.sleep(1.0)
        watcher.send_signal(signal.SIGTERM)
        stdout, stderr = watcher.communicate(timeout=60)
    finally:
        if watcher.poll() is None:
            watcher.kill()
    return {
        "live": live,
        "out": out,
        "latencies": latencies,
        "waited": waited,
        "psp_latency": psp_latency,
        "status": watcher.returncode,
        "stdout": stdout,
        "stderr": stderr,
        "root": root,
    }


def test_each_attitude_reaches_the_table_within_seconds(session):
    assert len(session["latencies"]) == 12
    slow = {run: t for run, t in session["latencies"].items() if not t < LATENCY_LIMIT_S}
    assert not slow, slow
    assert session["psp_latency"] < 60.0


def test_a_wind_on_waits_for_its_wind_off(session):
    assert session["waited"], "the page never said the early wind-on run was waiting"
    assert session["latencies"][LATE_WIND_OFF] < LATENCY_LIMIT_S


def test_a_bad_file_is_reported_once_and_the_watch_goes_on(session):
    lines = [line for line in session["stderr"].splitlines() if line.strip()]
    assert "Traceback" not in session["stderr"]
    assert sum("0099.h5" in line for line in lines) == 1, lines
    assert all("0099.h5" in line for line in lines), lines
    # Runs after the bad file were still reduced (the latencies above are finite).
    assert session["latencies"]["0025"] < LATENCY_LIMIT_S


def test_sigterm_ends_it_cleanly(session):
    assert session["status"] == 0, session["stderr"]
    assert "watch stopped" in session["stdout"]
    assert not [p for p in session["out"].rglob("*") if is_temporary(p)]


def test_final_products_are_the_batch_products(session, tmp_path):
    batch = tmp_path / "batch"
    assert main(["tables", "--raw", str(session["live"]), "--out", str(batch), "--no-plots"]) == 1  # 0099.h5 is bad
    assert main(["psp", "--raw", str(session["live"]), "--out", str(batch), "--no-plots"]) == 0
    for product in ("tables/coefficients.nc", "balance/runs.nc", "psp/a90_s60.nc"):
        assert (session["out"] / product).read_bytes() == (batch / product).read_bytes(), product


def test_a_restart_reduces_nothing_twice(session):
    watcher = _watch(session["live"], session["out"])
    try:
        _wait(lambda: False, 4.0)
        watcher.send_signal(signal.SIGTERM)
        stdout, stderr = watcher.communicate(timeout=60)
    finally:
        if watcher.poll() is None:
            watcher.kill()
    assert watcher.returncode == 0, stderr
    assert "watch stopped: 0 runs reduced in this session" in stdout, stdout


def test_the_polling_observer_works_too(tmp_path):
    """``--poll`` (network file systems): watchdog's polling observer. In its own process,
    as in use: netCDF and HDF5 must not be called from two threads of one process."""
    source = tmp_path / "source"
    write_demo_campaign(
        source, BalanceDemoSettings(alpha_deg=(0.0, 90.0), sigma_deg=(0.0,), wind_on_s=2.0, wind_off_s=1.0, no_load_s=1.0, settle_s=2.0, seed=5), psp=None
    )
    live, out = tmp_path / "live", tmp_path / "out"
    shutil.copytree(source, live, ignore=shutil.ignore_patterns("*.h5"))
    (live / "balance" / "runs").mkdir(exist_ok=True)
    watcher = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "pipeline",
            "watch",
            "--raw",
            str(live),
            "--out",
            str(out),
            "--poll",
            "--settle",
            "0.5",
            "--poll-interval",
            "0.25",
            "--no-plots",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        for path in sorted((source / "balance" / "runs").glob("*.h5")):
            shutil.copy(path, live / "balance" / "runs" / path.name)
        arrived = _wait(lambda: np.isfinite(_value(out, 90.0, 0.0)) and np.isfinite(_value(out, 0.0, 0.0)), LATENCY_LIMIT_S)
        watcher.send_signal(signal.SIGTERM)
        _, stderr = watcher.communicate(timeout=60)
    finally:
        if watcher.poll() is None:
            watcher.kill()
    assert arrived < LATENCY_LIMIT_S
    assert watcher.returncode == 0 and not stderr.strip(), stderr
