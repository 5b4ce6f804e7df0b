"""System faults and the whole-campaign command: refused writes, a full disk, stale
products, the umask, a run killed mid-write, two runs on one output, a failed sweep kick."""

from __future__ import annotations

import json
import os
import shutil
import signal
import stat
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from faults_support import WIND_ON_LAST, Workspace, record, run_cli, temporaries, tree_hash

from pipeline.io.atomic import remove_stale_temporaries

pytestmark = pytest.mark.slow


def _mount_reason() -> str | None:
    if os.geteuid() != 0:
        return "mounting a small tmpfs needs root"
    if shutil.which("mount") is None:
        return "no mount command"
    return None


@contextmanager
def tmpfs(path: Path, *, size: str, read_only=False):
    """A small tmpfs mounted at ``path`` (unmounted afterwards)."""
    path.mkdir(parents=True, exist_ok=True)
    options = f"size={size}" + (",ro" if read_only else "")
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)], capture_output=True, text=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.strip()}")
    try:
        yield path
    finally:
        subprocess.run(["umount", "-l", str(path)], capture_output=True)


def _common(outcome, ws: Workspace, before: str):
    assert "Traceback" not in outcome.stderr + outcome.stdout
    assert tree_hash(ws.raw) == before
    assert not temporaries(ws.out)


# --------------------------------------------------------------------------- refused writes
@pytest.mark.skipif(_mount_reason() is not None, reason=_mount_reason() or "")
@pytest.mark.parametrize("command", ["tables", "psp", "all"])
def test_out_on_a_read_only_file_system(command, workspace, capfd):
    ws = workspace
    before = tree_hash(ws.raw)
    with tmpfs(ws.root / "ro", size="1m", read_only=True) as mount:
        ws.out = mount / "out"
        argv = [command, "--raw", ws.raw, "--out", ws.out] + (["--kick", ws.kick] if command == "all" else [])
        outcome = run_cli(argv, capfd)
        record(f"out-read-only-{command}", "--out on a read-only file system", command, outcome, ws)
        assert outcome.status == 2
        assert len(outcome.lines) == 1 and "read-only" in outcome.lines[0] and str(mount) in outcome.lines[0], outcome.lines
        _common(outcome, ws, before)


@pytest.mark.parametrize("command", ["tables", "psp", "all"])
def test_out_naming_a_regular_file(command, workspace, capfd):
    ws = workspace
    ws.out.write_text("not a folder\n")
    before = tree_hash(ws.raw)
    argv = [command, "--raw", ws.raw, "--out", ws.out] + (["--kick", ws.kick] if command == "all" else [])
    outcome = run_cli(argv, capfd)
    record(f"out-is-a-file-{command}", "--out names an existing regular file", command, outcome, ws)
    assert outcome.status == 2
    assert len(outcome.lines) == 1 and str(ws.out) in outcome.lines[0] and "file" in outcome.lines[0], outcome.lines
    assert ws.out.read_text() == "not a folder\n"
    assert tree_hash(ws.raw) == before


@pytest.mark.skipif(_mount_reason() is not None, reason=_mount_reason() or "")
@pytest.mark.parametrize("command,size", [("tables", "160k"), ("psp", "1m"), ("all", "2m")])
def test_out_on_a_full_disk(command, size, workspace, capfd):
    ws = workspace
    before = tree_hash(ws.raw)
    with tmpfs(ws.root / "small", size=size) as mount:
        ws.out = mount / "out"
        argv = [command, "--raw", ws.raw, "--out", ws.out] + (["--kick", ws.kick] if command == "all" else [])
        outcome = run_cli(argv, capfd)
        record(f"out-disk-full-{command}", f"--out on a file system of {size}, too small for the products", command, outcome, ws)
        assert outcome.status == 2, outcome.stderr
        assert len(outcome.lines) == 1 and "no space left" in outcome.lines[0] and str(mount) in outcome.lines[0], outcome.lines
        _common(outcome, ws, before)


def test_all_without_the_campaign_folder(workspace, capfd):
    ws = workspace
    missing = ws.root / "no-such-campaign"
    outcome = run_cli(["all", "--raw", missing, "--out", ws.out, "--kick", ws.kick], capfd)
    record("all-raw-missing", "`all` with --raw naming no folder", "all", outcome, ws)
    assert outcome.status == 2
    assert len(outcome.lines) == 1 and str(missing) in outcome.lines[0] and "no such campaign folder" in outcome.lines[0]
    assert not ws.out.exists()


def test_all_with_nothing_producible_exits_2(workspace, capfd):
    ws = workspace
    (ws.raw / "campaign.toml").write_text("format = 'something else'\n")
    (ws.raw / "balance" / "calibration.toml").write_text("format = 'something else'\n")
    outcome = run_cli(["all", "--raw", ws.raw, "--out", ws.out, "--kick", ws.kick], capfd)
    record("all-nothing-written", "`all` on a campaign whose campaign.toml and calibration.toml are of another format", "all", outcome, ws)
    assert outcome.status == 2
    assert outcome.lines and all(".toml" in line for line in outcome.lines), outcome.lines
    assert not (ws.out / "tables" / "coefficients.nc").exists()
    assert "Traceback" not in outcome.stderr


# --------------------------------------------------------------------------- stale products
def test_products_of_failed_inputs_do_not_look_current(workspace, tiny_products, capfd):
    """Defect 2 of issue 8: break one TIFF and one wind-on log after a good `all`."""
    ws = workspace
    shutil.copytree(tiny_products, ws.out)
    outcome = run_cli(["all", "--raw", ws.raw, "--out", ws.out, "--kick", ws.kick], capfd)
    assert outcome.status == 0, outcome.stderr
    assert (ws.out / "psp" / "a90_s60.nc").exists() and (ws.out / "trajectory" / "paper-fig10.json").exists()

    frame = ws.condition() / "on_001.tif"
    frame.write_bytes(frame.read_bytes()[:5000])
    log = ws.log(WIND_ON_LAST)
    log.write_bytes(log.read_bytes()[:3000])
    before = tree_hash(ws.raw)
    outcome = run_cli(["all", "--raw", ws.raw, "--out", ws.out, "--kick", ws.kick], capfd)
    record("all-stale-products", "`all` again after breaking one TIFF and one wind-on log", "all", outcome, ws)
    _common(outcome, ws, before)
    assert outcome.status == 1
    # One stderr line per bad input (the log, the condition, the flight that needs the whole table).
    assert len(outcome.lines) == 3, outcome.lines
    assert any("0025.h5" in line for line in outcome.lines)
    assert any("a90_s60" in line and "on_001.tif" in line for line in outcome.lines)
    assert any("coefficients.nc" in line and "NaN" in line for line in outcome.lines)
    assert "0025.h5" not in outcome.stdout  # failures go to stderr, the summary to stdout
    assert "12 wind-on runs reduced" not in outcome.stdout and "11 wind-on runs reduced, 1 rejected" in outcome.stdout

    assert not (ws.out / "psp" / "a90_s60.nc").exists()
    assert (ws.out / "psp" / "a30_s60.nc").exists()
    assert not list((ws.out / "trajectory").glob("paper-fig10.*"))
    assert not list((ws.out / "qa").glob("trajectory_paper-fig10_*.png"))
    runs = xr.open_dataset(ws.out / "balance" / "runs.nc")
    assert "0025" in list(runs["run_id"].values)  # listed as rejected, not vanished
    page = (ws.out / "qa" / "index.html").read_text()
    assert "a90_s60" in page and "on_001.tif" in page  # the failure is on the page
    assert "0025.h5" in page
    assert "paper-fig10</td>" not in page  # no flight shown as current


def test_a_rejected_header_is_counted(workspace, capfd):
    """Defect 9: a wind-on refused at the header is in runs.nc, the QA table and the count."""
    ws = workspace
    log = ws.log(WIND_ON_LAST)
    log.write_bytes(b"\x89HDF\r\n\x1a\n" + b"\0" * 64)
    outcome = run_cli(["all", "--raw", ws.raw, "--out", ws.out, "--kick", ws.kick], capfd)
    record("all-header-rejected", "a wind-on log whose header cannot be read, under `all`", "all", outcome, ws)
    assert outcome.status == 1
    assert "11 wind-on runs reduced, 1 rejected" in outcome.stdout
    page = (ws.out / "qa" / "index.html").read_text()
    assert "Rejected runs" in page and "<td>0025</td>" in page


# --------------------------------------------------------------------------- modes
@pytest.mark.parametrize("umask,expected", [(0o022, 0o644), (0o027, 0o640), (0o002, 0o664)])
def test_products_follow_the_umask(umask, expected, workspace, capfd):
    ws = workspace
    old = os.umask(umask)
    try:
        outcome = run_cli(["psp", "--raw", ws.raw, "--out", ws.out], capfd)
    finally:
        os.umask(old)
    assert outcome.status == 0, outcome.stderr
    products = [p for p in ws.out.rglob("*") if p.is_file() and not p.name.startswith(".")]
    assert products
    modes = {p.name: stat.S_IMODE(p.stat().st_mode) for p in products}
    assert set(modes.values()) == {expected}, modes
    record(f"umask-{umask:03o}", f"products written under umask {umask:03o}", "psp", outcome, ws, note=f"(every product mode {expected:03o})")


# --------------------------------------------------------------------------- killed and concurrent runs
def _pipeline(*args) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "pipeline", *map(str, args)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _dead_pid() -> int:
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def test_a_run_killed_mid_write_is_recovered(workspace, capfd):
    ws = workspace
    child = _pipeline("psp", "--raw", ws.raw, "--out", ws.out)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and child.poll() is None and not temporaries(ws.out):
        time.sleep(0.005)
    seen_temporary = bool(temporaries(ws.out))
    child.send_signal(signal.SIGKILL)
    child.wait(timeout=30)
    # Whatever the kill left, plus a temporary of another dead run and one of a live run.
    stale = ws.out / "psp" / f".a30_s60.nc.{_dead_pid()}-0badc0de.tmp"
    live = ws.out / "psp" / f".a30_s60.nc.{os.getpid()}-00c0ffee.tmp"
    for path in (stale, live):
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(b"half a product")
    before = tree_hash(ws.raw)
    outcome = run_cli(["psp", "--raw", ws.raw, "--out", ws.out], capfd)
    record(
        "killed-mid-write",
        "`psp` killed (SIGKILL) while writing, then run again",
        "psp",
        outcome,
        ws,
        note="(the re-run removes the dead run's temporary files, keeps a live run's)",
    )
    assert outcome.status == 0, outcome.stderr
    assert tree_hash(ws.raw) == before
    assert not stale.exists()
    assert live.exists()  # a temporary of a process still alive is never touched
    live.unlink()
    assert not temporaries(ws.out)
    for name in ("a90_s60", "a30_s60"):
        assert int(xr.open_dataset(ws.out / "psp" / f"{name}.nc")["mask"].sum()) > 1000
    assert seen_temporary or child.returncode is not None


def test_two_runs_on_one_output_folder(workspace, capfd):
    ws = workspace
    first = _pipeline("all", "--raw", ws.raw, "--out", ws.out, "--kick", ws.kick)
    lock = ws.out / ".pipeline.lock"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not (lock.exists() and lock.read_text().strip() == str(first.pid)):
        time.sleep(0.01)
    assert first.poll() is None, "the first run ended before the second could start"
    second = run_cli(["all", "--raw", ws.raw, "--out", ws.out, "--kick", ws.kick], capfd)
    record("two-runs-at-once", "a second `all` on the same output while the first runs", "all", second, ws, note="(the first run finishes normally)")
    out, err = first.communicate(timeout=300)
    assert second.status == 2
    assert len(second.lines) == 1 and f"pid {first.pid}" in second.lines[0] and str(ws.out) in second.lines[0]
    assert first.returncode == 0, err
    assert "Traceback" not in err
    assert not temporaries(ws.out)
    # The folder is free again once the first run has ended.
    third = run_cli(["all", "--raw", ws.raw, "--out", ws.out, "--kick", ws.kick], capfd)
    assert third.status == 0 and "skipped (unchanged)" in third.stdout


def test_remove_stale_temporaries_only_touches_its_own_pattern(tmp_path):
    keep = [tmp_path / ".notes.tmp", tmp_path / "data.tmp", tmp_path / f".x.nc.{os.getpid()}-abcdef01.tmp"]
    gone = [tmp_path / "sub" / f".x.nc.{_dead_pid()}-abcdef01.tmp"]
    for path in keep + gone:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text("x")
    assert sorted(remove_stale_temporaries(tmp_path)) == sorted(gone)
    assert all(p.exists() for p in keep)


# --------------------------------------------------------------------------- the sweep
def test_a_failed_sweep_kick_is_reported(workspace, tiny_products, capfd):
    """Defect 10: a sweep kick that does not land is a stderr line, not a silent NaN."""
    from pipeline.io.kick import read_kick
    from pipeline.stages.trajectory import load_lookup
    from pipeline.trajectory.batch import with_initial
    from pipeline.trajectory.flight import simulate_flight

    ws = workspace
    shutil.copytree(tiny_products, ws.out)
    table = ws.out / "tables" / "coefficients.nc"
    lookup, _ = load_lookup(table)
    base = read_kick(ws.kick)
    # Choose the time limit from the flights themselves: the main kick lands, the
    # longest-flying sweep kick does not.
    hang = {}
    for spin in (0.1, 0.25, 1.0, 3.0, 5.0):
        for roll in (0.0, 90.0, 180.0, 270.0):
            hang[(spin, roll)] = simulate_flight(with_initial(base, spin_rev_s=spin, roll_deg=roll), lookup, dense=False).hang_time_s
    main_hang = simulate_flight(base, lookup, dense=False).hang_time_s
    longer = {k: v for k, v in hang.items() if v > main_hang + 2e-3}
    assert longer, "no sweep kick flies longer than the main kick"
    (spin, roll), longest = max(longer.items(), key=lambda item: item[1])
    limit = 0.5 * (main_hang + longest)
    text = ws.kick.read_text().split("[sweep]")[0]
    ws.kick.write_text(text + f"\n[simulation]\nmax_time_s = {limit}\n\n[sweep]\nspins_rev_s = [{spin}]\nrolls_deg = [{roll}, {(roll + 180) % 360}]\n")
    outcome = run_cli(["trajectory", "--tables", table, "--kick", ws.kick, "--out", ws.out, "--sweep"], capfd)
    record("sweep-kick-fails", "a spin-sweep kick that does not land in max_time_s (the main kick does)", "trajectory", outcome, ws)
    assert outcome.status == 1, outcome.stderr
    assert outcome.lines and all("kick.toml: spin sweep: kick at spin" in line for line in outcome.lines), outcome.lines
    sweep = xr.open_dataset(ws.out / "trajectory" / "spin_sweep.nc")
    assert int(sweep["failed_kicks"]) == len(outcome.lines)
    assert np.isnan(sweep["hang_time"].values).sum() >= 1
    assert json.loads((ws.out / "trajectory" / "paper-fig10.json").read_text())["hang_time_s"] < limit


# --------------------------------------------------------------------------- partial campaigns
def test_all_on_a_balance_only_campaign(workspace, capfd):
    ws = workspace
    shutil.rmtree(ws.raw / "psp")
    text = (ws.raw / "campaign.toml").read_text()
    (ws.raw / "campaign.toml").write_text(text.split("[psp]")[0])
    outcome = run_cli(["all", "--raw", ws.raw, "--out", ws.out, "--kick", ws.kick], capfd)
    record("all-balance-only", "`all` on a campaign with balance data only", "all", outcome, ws)
    assert outcome.status == 0, outcome.stderr
    assert "psp        not applicable" in outcome.stdout
    page = (ws.out / "qa" / "index.html").read_text()
    assert "No PSP products" in page and "balance_cy_vs_sigma.png" in page


def test_all_on_a_psp_only_campaign(workspace, capfd):
    ws = workspace
    shutil.rmtree(ws.raw / "balance")
    outcome = run_cli(["all", "--raw", ws.raw, "--out", ws.out, "--kick", ws.kick], capfd)
    record("all-psp-only", "`all` on a campaign with PSP data only", "all", outcome, ws)
    assert outcome.status == 0, outcome.stderr
    assert "tables     not applicable" in outcome.stdout and "trajectory not applicable" in outcome.stdout
    page = (ws.out / "qa" / "index.html").read_text()
    assert "No balance products" in page and "psp_cp_sigma_sweep.png" in page


@pytest.mark.skipif(os.geteuid() == 0, reason="root reads every file whatever its mode, so an unreadable file cannot be made")
def test_an_unreadable_campaign_file(workspace, capfd):
    ws = workspace
    (ws.raw / "campaign.toml").chmod(0)
    try:
        outcome = run_cli(["tables", "--raw", ws.raw, "--out", ws.out], capfd)
    finally:
        (ws.raw / "campaign.toml").chmod(0o644)
    record("campaign-unreadable", "campaign.toml without read permission", "tables", outcome, ws)
    assert outcome.status == 2
    assert len(outcome.lines) == 1 and "campaign.toml" in outcome.lines[0] and "cannot be read" in outcome.lines[0]


def test_qa_alone_on_products(workspace, tiny_products, capfd):
    ws = workspace
    shutil.copytree(tiny_products, ws.out)
    outcome = run_cli(["qa", "--raw", ws.raw, "--out", ws.out], capfd)
    record("qa-alone", "`qa` by itself on the products of an earlier `all`", "qa", outcome, ws)
    assert outcome.status == 0 and not outcome.lines, outcome.stderr
    assert "figures_on_page 20" in outcome.stdout  # 17, and the dispersion's three since issue 12
