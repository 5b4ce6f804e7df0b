"""Kick files (TOML)."""

from __future__ import annotations

from pathlib import Path

from ..config import KickConfig, kick_from_mapping
from ..errors import ConfigError, RawDataError
from .campaign import read_toml


def read_kick(path) -> KickConfig:
    """Read and validate a kick file (interfaces.md)."""
    path = Path(path)
    try:
        doc = read_toml(path)
    except RawDataError as exc:
        raise ConfigError(path, exc.reason) from None
    return kick_from_mapping(doc, path)
