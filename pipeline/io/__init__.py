"""The edges: every function that opens a file lives here.

The names below are imported on first use (PEP 562), so a command that only needs the
lock and the atomic writer does not import xarray and h5py before it knows what it runs.
"""

from importlib import import_module

_WHERE = {
    "BalanceLog": "balance_log",
    "read_balance_log": "balance_log",
    "read_balance_log_header": "balance_log",
    "read_balance_log_identity": "balance_log",
    "read_campaign": "campaign",
    "read_calibration": "campaign",
    "find_balance_logs": "campaign",
    "write_dataset_atomic": "netcdf",
    "read_dataset": "netcdf",
}

__all__ = list(_WHERE)


def __getattr__(name):
    if name in _WHERE:
        return getattr(import_module(f".{_WHERE[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_WHERE))
