"""NetCDF products: atomic writes and reads."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import xarray as xr

from ..errors import ProductError


def write_dataset_atomic(dataset: xr.Dataset, path) -> Path:
    """Write ``dataset`` as NetCDF-4 to ``path`` through a temporary file and a rename.

    A reader never sees a half-written product, and a failed write leaves the old one.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    # CF 2.5.1: coordinate variables carry no _FillValue (they never hold missing values).
    encoding = {name: {"_FillValue": None} for name in dataset.coords if dataset[name].dtype.kind in "fiu"}
    try:
        dataset.to_netcdf(tmp, engine="netcdf4", format="NETCDF4", encoding=encoding)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def read_dataset(path) -> xr.Dataset:
    """Load a NetCDF product fully into memory (the file is closed on return)."""
    path = Path(path)
    if not path.exists():
        raise ProductError(path, "file is missing")
    try:
        with xr.open_dataset(path, engine="netcdf4") as ds:
            return ds.load()
    except (OSError, ValueError) as exc:
        raise ProductError(path, f"not a readable NetCDF file ({type(exc).__name__})") from None
