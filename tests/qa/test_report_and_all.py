"""The whole-campaign command (stage skipping by content hash), the QA page in a real
headless browser, and ``info``."""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest

from pipeline.cli import main

pytestmark = pytest.mark.slow
KICK = Path(__file__).resolve().parents[2] / "kicks" / "paper-fig10.toml"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-logging=stderr",
    "--v=0",
    "--virtual-time-budget=8000",
]


def _statuses(out):
    lines = out.splitlines()
    return {
        m.group(1): m.group(2).strip() for m in (re.match(r"\s+(tables|psp|trajectory|dispersion|qa)\s+(\S+(?: \(unchanged\))?)", line) for line in lines) if m
    }


@pytest.fixture(scope="module")
def campaign_run(small_full_campaign, tmp_path_factory):
    out = tmp_path_factory.mktemp("all_out")
    kick = out.parent / "kick.toml"
    # The paper's kick with a 2 x 3 sweep: the default sweep (264 flights) adds nothing here.
    text = KICK.read_text().replace("spin_study_samples = 100", "spin_study_samples = 10").replace("samples = 2000", "samples = 200")
    kick.write_text(text + "\n[sweep]\nspins_rev_s = [0.25, 2.0]\nrolls_deg = [0.0, 120.0, 240.0]\n")
    return out, kick


def test_all_runs_every_stage_then_skips_them(campaign_run, small_full_campaign, capsys):
    out, kick = campaign_run
    assert main(["all", "--raw", str(small_full_campaign), "--out", str(out), "--kick", str(kick)]) == 0
    first = capsys.readouterr().out
    assert _statuses(first) == {"tables": "ran", "psp": "ran", "trajectory": "ran", "dispersion": "ran", "qa": "ran"}, first
    assert "hang time" in first and "registration RMS" in first and "wind-on runs reduced" in first
    assert len(first.splitlines()) < 25  # one screen
    assert main(["all", "--raw", str(small_full_campaign), "--out", str(out), "--kick", str(kick)]) == 0
    second = capsys.readouterr().out
    assert set(_statuses(second).values()) == {"skipped (unchanged)"}, second
    # A changed kick (content, not time) re-runs the trajectory and the page only.
    kick.write_text(kick.read_text().replace("speed_mps = 25.0", "speed_mps = 24.0"))
    assert main(["all", "--raw", str(small_full_campaign), "--out", str(out), "--kick", str(kick)]) == 0
    third = _statuses(capsys.readouterr().out)
    assert third == {"tables": "skipped (unchanged)", "psp": "skipped (unchanged)", "trajectory": "ran", "dispersion": "ran", "qa": "ran"}, third
    # A damaged product is noticed and re-made.
    (out / "tables" / "coefficients.nc").write_bytes(b"broken")
    assert main(["all", "--raw", str(small_full_campaign), "--out", str(out), "--kick", str(kick)]) == 0
    assert _statuses(capsys.readouterr().out)["tables"] == "ran"


@pytest.mark.skipif(CHROMIUM is None, reason="no chromium on this machine (.ci/run installs Debian's chromium)")
def test_report_loads_in_a_real_browser(campaign_run, small_full_campaign):
    out, kick = campaign_run
    if not (out / "qa" / "index.html").exists():
        assert main(["all", "--raw", str(small_full_campaign), "--out", str(out), "--kick", str(kick)]) in (0, 1)
    page = (out / "qa" / "index.html").resolve()
    html_text = page.read_text()
    for section in ("Campaign and conditions", "Balance health", "Aerodynamic coefficients", "Pressure-sensitive paint", "Trajectory"):
        assert section in html_text
    assert html_text.index("Balance health") < html_text.index("Pressure-sensitive paint") < html_text.index("Trajectory")
    with tempfile.TemporaryDirectory() as profile:
        run = subprocess.run(
            [CHROMIUM, *CHROMIUM_FLAGS, f"--user-data-dir={profile}", "--dump-dom", page.as_uri()],
            capture_output=True,
            text=True,
            timeout=120,
        )
    body = re.search(r"<body[^>]*>", run.stdout)
    assert body, run.stderr[-2000:]
    attrs = dict(re.findall(r'(data-[a-z-]+)="([^"]*)"', body.group(0)))
    assert attrs.get("data-loaded") == "yes"
    assert int(attrs["data-images"]) >= 14
    assert attrs["data-broken-images"] == ""
    assert attrs["data-errors"] == "0"
    console_errors = [line for line in run.stderr.splitlines() if "CONSOLE" in line and ("rror" in line or "Uncaught" in line)]
    assert not console_errors, console_errors
    shot = out / "qa" / "report-screenshot.png"
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run(
            [CHROMIUM, *CHROMIUM_FLAGS, f"--user-data-dir={profile}", "--window-size=1300,2400", f"--screenshot={shot}", page.as_uri()],
            capture_output=True,
            text=True,
            timeout=120,
        )
    assert shot.stat().st_size > 50_000


def test_info_prints_provenance(campaign_run, small_full_campaign, capsys, tmp_path):
    out, kick = campaign_run
    if not (out / "trajectory" / "paper-fig10.json").exists():
        main(["all", "--raw", str(small_full_campaign), "--out", str(out), "--kick", str(kick)])
    capsys.readouterr()
    for product in (
        "tables/coefficients.nc",
        "balance/runs.nc",
        "psp/a90_s60.nc",
        "trajectory/paper-fig10.json",
        "trajectory/paper-fig10.nc",
        "qa/balance_cy_vs_sigma.png",
        "qa/psp_taps.png",
    ):
        assert main(["info", str(out / product)]) == 0, product
        text = capsys.readouterr().out
        assert "software_version: " in text and "inputs_combined_sha256" in text and "parameters" in text, product
    assert main(["info", str(out / "tables/coefficients.nc")]) == 0
    assert "balance/calibration.toml" in capsys.readouterr().out  # every input is listed
    stray = tmp_path / "notes.txt"
    stray.write_text("hello")
    assert main(["info", str(stray)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "notes.txt" in err[0]
