"""Readers of a campaign's TOML files and its file listing."""

from __future__ import annotations

import tomllib
from pathlib import Path

from ..config import BalanceCalibration, CampaignConfig, calibration_from_mapping, campaign_from_mapping
from ..errors import RawDataError
from .reading import read_refusal


def read_toml(path) -> dict:
    """Parse a TOML file; a missing or malformed one is a :class:`RawDataError`."""
    path = Path(path)
    try:
        with open(path, "rb") as handle:
            return tomllib.load(handle)
    except OSError as exc:
        raise read_refusal(path, exc) from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise RawDataError(path, f"not valid TOML ({str(exc).splitlines()[0]})") from None


def read_campaign(raw_dir) -> CampaignConfig:
    """Read ``campaign.toml`` of a campaign folder."""
    path = Path(raw_dir) / "campaign.toml"
    return campaign_from_mapping(read_toml(path), path)


def read_calibration(raw_dir) -> BalanceCalibration:
    """Read ``balance/calibration.toml`` of a campaign folder."""
    path = Path(raw_dir) / "balance" / "calibration.toml"
    return calibration_from_mapping(read_toml(path), path)


def find_balance_logs(raw_dir) -> list[Path]:
    """The ``balance/runs/*.h5`` files of a campaign, sorted by name."""
    return sorted((Path(raw_dir) / "balance" / "runs").glob("*.h5"))
