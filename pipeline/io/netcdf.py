"""NetCDF products: atomic writes and reads."""

from __future__ import annotations

from pathlib import Path

import xarray as xr

from ..errors import ProductError
from .atomic import atomic_path


def write_dataset_atomic(dataset: xr.Dataset, path) -> Path:
    """Write ``dataset`` as NetCDF-4 to ``path`` through :func:`~pipeline.io.atomic.atomic_path`.

    A reader never sees a half-written product, and a failed write leaves the old one.
    """
    path = Path(path)
    # CF 2.5.1: coordinate variables carry no _FillValue (they never hold missing values).
    encoding = {name: {"_FillValue": None} for name in dataset.coords if dataset[name].dtype.kind in "fiu"}
    with atomic_path(path) as tmp:
        dataset.to_netcdf(tmp, engine="netcdf4", format="NETCDF4", encoding=encoding)
    return path


def read_dataset(path) -> xr.Dataset:
    """Load a NetCDF product fully into memory (the file is closed on return)."""
    path = Path(path)
    if not path.is_file():
        raise ProductError(path, "file is missing" if not path.exists() else "is not a file")
    try:
        with xr.open_dataset(path, engine="netcdf4") as ds:
            return ds.load()
    except (OSError, ValueError, RuntimeError) as exc:
        raise ProductError(path, f"not a readable NetCDF file ({type(exc).__name__})") from None
