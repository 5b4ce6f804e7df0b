"""Kick files (TOML)."""

from __future__ import annotations

import csv
from pathlib import Path

from ..config import KickConfig, KickTable, kick_from_mapping, kick_table_from_rows
from ..errors import ConfigError, RawDataError
from .campaign import read_toml
from .reading import read_refusal


def read_kick(path) -> KickConfig:
    """Read and validate a kick file (interfaces.md)."""
    path = Path(path)
    try:
        doc = read_toml(path)
    except RawDataError as exc:
        raise ConfigError(path, exc.reason) from None
    return kick_from_mapping(doc, path)


def read_kick_table(path) -> KickTable:
    """Read and validate a ``--kicks`` table (CSV with a header, interfaces.md)."""
    path = Path(path)
    try:
        with open(path, newline="", encoding="utf-8") as handle:
            lines = [row for row in csv.reader(handle) if row and any(cell.strip() for cell in row)]
    except OSError as exc:
        refusal = read_refusal(path, exc)
        raise ConfigError(path, refusal.reason) from None
    except UnicodeDecodeError:
        raise ConfigError(path, "is not UTF-8 text") from None
    except csv.Error as exc:
        raise ConfigError(path, f"not a CSV table ({exc})") from None
    if not lines:
        raise ConfigError(path, "is empty (a kicks table needs a header row)")
    return kick_table_from_rows(lines[0], lines[1:], path)
