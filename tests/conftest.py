"""Shared fixtures: a small virtual-tunnel campaign, written once per session."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from hypothesis import settings

from pipeline.virtual_tunnel import QUICK_BALANCE, write_demo_campaign

# Property tests draw from a fixed seed: the same examples on every run and in CI (a
# failure found once is found again, and CI never turns red by chance).
settings.register_profile("seeded", derandomize=True)
settings.load_profile("seeded")

#: Small but complete: four alphas of Fig. 2, sigma by 30 deg, 8-s wind-on records.
SMALL_BALANCE = QUICK_BALANCE


@pytest.fixture(scope="session")
def small_campaign(tmp_path_factory) -> Path:
    """A read-only-by-convention demo campaign; copy it before breaking it."""
    raw = tmp_path_factory.mktemp("small_campaign") / "raw"
    write_demo_campaign(raw, SMALL_BALANCE, psp=None)
    return raw


@pytest.fixture
def campaign_copy(small_campaign, tmp_path) -> Path:
    """A private copy of the small campaign that a test may damage."""
    raw = tmp_path / "raw"
    shutil.copytree(small_campaign, raw)
    return raw


from pipeline.virtual_tunnel import DEMO_CONDITIONS, PspDemoSettings  # noqa: E402

#: Three PSP conditions of the demo (Fig. 5d, Fig. 5b, Fig. 6b) with fewer frames.
SMALL_PSP = PspDemoSettings(
    conditions=tuple(c for c in DEMO_CONDITIONS if c.id in ("a90_s60", "a90_s00", "a30_s60")),
    frames=8,
    dark_frames=2,
)


@pytest.fixture(scope="session")
def small_psp_campaign(tmp_path_factory) -> Path:
    """A PSP-only demo campaign (copy it before breaking it)."""
    raw = tmp_path_factory.mktemp("small_psp") / "raw"
    write_demo_campaign(raw, psp=SMALL_PSP, balance=False)
    return raw


@pytest.fixture(scope="session")
def small_full_campaign(tmp_path_factory) -> Path:
    """Balance and PSP together, small (for the whole-campaign command and the report)."""
    raw = tmp_path_factory.mktemp("small_full") / "raw"
    write_demo_campaign(raw, SMALL_BALANCE, psp=SMALL_PSP)
    return raw
