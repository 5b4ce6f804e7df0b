"""Stage runners: read through :mod:`pipeline.io`, call the pure stage functions, write products.

Each runner returns a :class:`StageReport` listing what was produced and every input that
failed (one line each); :mod:`pipeline.cli` prints the failures and sets the exit status.
"""

from .report import StageReport

__all__ = ["StageReport"]
