"""The one translation of a refused read into a one-line :class:`RawDataError`."""

from __future__ import annotations

from pathlib import Path

from ..errors import RawDataError


def read_refusal(path, exc: OSError, *, missing: str = "file is missing") -> RawDataError:
    """Why ``path`` could not be opened for reading, in a few words."""
    path = Path(path)
    if isinstance(exc, FileNotFoundError):
        return RawDataError(path, missing)
    if isinstance(exc, IsADirectoryError):
        return RawDataError(path, "is a folder, not a file")
    return RawDataError(path, f"cannot be read ({exc.strerror or type(exc).__name__})")
