"""Fixtures of the fault-injection suite (helpers in ``faults_support``).

``make reliability`` runs the suite with ``RELIABILITY_DOC`` set; the session then writes
``docs/reliability.md`` from what every case recorded.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
from faults_support import RESULTS, TINY_BALANCE, TINY_PSP, Workspace, tiny_kick_text, write_reliability_doc

from pipeline.cli import main
from pipeline.virtual_tunnel import write_demo_campaign


@pytest.fixture(scope="session")
def tiny_campaign(tmp_path_factory) -> Path:
    raw = tmp_path_factory.mktemp("tiny") / "raw"
    write_demo_campaign(raw, TINY_BALANCE, psp=TINY_PSP)
    return raw


@pytest.fixture(scope="session")
def tiny_products(tiny_campaign, tmp_path_factory) -> Path:
    """The clean products of ``all`` on the tiny campaign (copied where a case needs them)."""
    out = tmp_path_factory.mktemp("tiny_out") / "out"
    kick = out.parent / "kick.toml"
    kick.write_text(tiny_kick_text())
    assert main(["all", "--raw", str(tiny_campaign), "--out", str(out), "--kick", str(kick)]) == 0
    return out


@pytest.fixture
def workspace(tiny_campaign, tmp_path) -> Workspace:
    raw = tmp_path / "raw"
    shutil.copytree(tiny_campaign, raw)
    kick = tmp_path / "kick.toml"
    kick.write_text(tiny_kick_text())
    return Workspace(tmp_path, raw, tmp_path / "out", kick)


def pytest_sessionfinish(session, exitstatus):
    target = os.environ.get("RELIABILITY_DOC")
    if target and RESULTS:
        write_reliability_doc(Path(target), RESULTS)
