"""User-facing failures: one exception type per kind, printed as one line by the CLI."""

from __future__ import annotations

from pathlib import Path


class PipelineError(Exception):
    """Base of every failure caused by the user's input rather than by a bug."""


class RawDataError(PipelineError):
    """A raw input file is unreadable or breaks the raw format.

    Parameters
    ----------
    path : path-like
        The offending file (or folder).
    reason : str
        What is wrong, in a few words.
    """

    def __init__(self, path, reason: str):
        self.path = Path(path)
        self.reason = reason
        super().__init__(f"{self.path}: {reason}")


class ConfigError(PipelineError):
    """A configuration or kick file is malformed (unknown key, bad value)."""

    def __init__(self, path, reason: str):
        self.path = Path(path) if path is not None else None
        self.reason = reason
        where = f"{self.path}: " if self.path is not None else ""
        super().__init__(f"{where}{reason}")


class RunRejected(PipelineError):
    """A balance run was read but cannot be reduced (clipping, no convergence, ...)."""

    def __init__(self, run_id: str, reason: str, path=None):
        self.run_id = run_id
        self.reason = reason
        self.path = Path(path) if path is not None else None
        where = str(self.path) if self.path is not None else f"run {run_id}"
        super().__init__(f"{where}: {reason}")


class ProductError(PipelineError):
    """A product (table, kick result) needed as input is missing or malformed."""

    def __init__(self, path, reason: str):
        self.path = Path(path)
        self.reason = reason
        super().__init__(f"{self.path}: {reason}")
