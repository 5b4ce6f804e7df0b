"""User-facing failures: one exception type per kind, printed as one line by the CLI."""

from __future__ import annotations

from pathlib import Path


class PipelineError(Exception):
    """Base of every failure caused by the user's input rather than by a bug."""


class _PathError(PipelineError):
    """A failure that belongs to one file or folder: printed as ``path: reason``.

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

    def __reduce__(self):  # pickled back from a worker process or a dask task
        return (type(self), (self.path, self.reason))


class RawDataError(_PathError):
    """A raw input file is unreadable or breaks the raw format."""


class ProductError(_PathError):
    """A product (table, kick result) needed as input is missing or malformed."""


class ProductWriteError(_PathError):
    """The system refused to write a product (read-only, not a folder, disk full, ...).

    The stage cannot run: exit status 2, one line naming the path and the reason.
    """


class OutputBusyError(_PathError):
    """Another pipeline run holds the output folder."""


class ConfigError(PipelineError):
    """A configuration or kick file is malformed (unknown key, bad value)."""

    def __init__(self, path, reason: str):
        self.path = Path(path) if path is not None else None
        self.reason = reason
        where = f"{self.path}: " if self.path is not None else ""
        super().__init__(f"{where}{reason}")

    def __reduce__(self):
        return (type(self), (self.path, self.reason))


class ReductionError(PipelineError):
    """An input could not be reduced; the message is the command line's stderr line."""

    def __init__(self, line: str):
        self.line = line
        super().__init__(line)

    def __reduce__(self):
        return (type(self), (self.line,))
