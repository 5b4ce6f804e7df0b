"""The edges: every function that opens a file lives here."""

from .balance_log import BalanceLog, read_balance_log, read_balance_log_header, read_balance_log_identity
from .campaign import find_balance_logs, read_calibration, read_campaign
from .netcdf import read_dataset, write_dataset_atomic

__all__ = [
    "BalanceLog",
    "read_balance_log",
    "read_balance_log_header",
    "read_balance_log_identity",
    "read_campaign",
    "read_calibration",
    "find_balance_logs",
    "write_dataset_atomic",
    "read_dataset",
]
