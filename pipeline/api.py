"""The library face of the pipeline: open a table, fly kicks, reduce a campaign in memory.

Every function here is what the command line runs, minus the writing: the stage runners
of :mod:`pipeline.stages` call the same functions and then write the products, so a
notebook gets the numbers of the files to the last bit. Errors are the command line's
one-line exceptions, subclasses of :class:`pipeline.PipelineError`.

Examples
--------
>>> import pipeline
>>> table = pipeline.open_table("processed/tables/coefficients.nc")   # doctest: +SKIP
>>> flight = pipeline.fly(table, spin_rev_s=1.0)                       # doctest: +SKIP
>>> flight.summary["hang_time_s"]                                      # doctest: +SKIP
4.17
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from .config import KickConfig, KickTable, PspParameters, ReductionParameters, kick_from_mapping, kick_table_from_rows
from .errors import ConfigError, ProductError, RawDataError, ReductionError
from .io.kick import read_kick
from .io.netcdf import read_dataset
from .tables import validate_coefficient_table

PathType = str | PathLike
TableLike = xr.Dataset | str | PathLike
KickLike = KickConfig | Mapping | str | PathLike | None

__all__ = ["Flight", "Dispersion", "open_table", "fly", "fly_many", "disperse", "reduce_balance", "reduce_psp"]


def open_table(path: PathType) -> xr.Dataset:
    """Read and validate an alpha-sigma coefficient table (``coefficients.nc``).

    Parameters
    ----------
    path : str or path-like
        The NetCDF file.

    Returns
    -------
    xarray.Dataset
        In memory (the file is closed): ``CD CL CY CM`` (alpha, sigma) with their standard
        errors, as ``interfaces.md`` describes.

    Raises
    ------
    ProductError
        The file is missing, unreadable or not a coefficient table.
    """
    path = Path(path)
    table = read_dataset(path)
    problems = validate_coefficient_table(table)
    if problems:
        raise ProductError(path, "; ".join(problems))
    return table


def _table(table: TableLike) -> tuple[xr.Dataset, Path]:
    if isinstance(table, xr.Dataset):
        return table, Path(table.encoding.get("source", "<table>"))
    return open_table(table), Path(table)


def _listed(value):
    if isinstance(value, tuple):
        return [_listed(v) for v in value]
    if isinstance(value, dict):
        return {k: _listed(v) for k, v in value.items()}
    return value


def _kick(kick: KickLike, overrides: Mapping[str, Any]) -> KickConfig:
    """A validated kick from a file, a mapping or a KickConfig, with ``[initial]`` overrides."""
    if kick is None:
        base = KickConfig()
    elif isinstance(kick, KickConfig):
        base = kick
    elif isinstance(kick, Mapping):
        base = kick_from_mapping(kick, "<kick mapping>")
    else:
        base = read_kick(kick)
    if not overrides:
        return base
    doc = _listed(dataclasses.asdict(base))
    unknown = [k for k in overrides if k not in doc["initial"]]
    if unknown:
        raise ConfigError(None, f"unknown [initial] key '{unknown[0]}' (known: {', '.join(doc['initial'])})")
    doc["initial"].update(_listed(dict(overrides)))
    return kick_from_mapping(doc, "<kick overrides>")


@dataclass(frozen=True)
class Flight:
    """One simulated kick.

    Attributes
    ----------
    kick : KickConfig
        The kick flown (validated, overrides applied).
    summary : dict
        The keys of ``<name>.json``: hang time [s], maximum height [m], landing point [m],
        range [m], lateral deviation [m], apex time [s].
    history : xarray.Dataset
        The time history of ``<name>.nc``.
    """

    kick: KickConfig
    summary: dict
    history: xr.Dataset


def fly(table: TableLike, kick: KickLike = None, /, **initial: Any) -> Flight:
    """Fly one kick from a coefficient table (the ``trajectory`` command's flight).

    Parameters
    ----------
    table : xarray.Dataset or path
        A complete coefficient table (:func:`open_table`).
    kick : KickConfig, mapping, path or None, optional
        A kick file, a mapping shaped like one, or None for the paper's Fig. 10 kick.
    **initial
        ``[initial]`` keys to override, e.g. ``speed_mps=27.0, roll_deg=30.0``; the
        units are the kick file's (m/s, degrees, rev/s, m).

    Returns
    -------
    Flight

    Raises
    ------
    ConfigError
        An unknown or out-of-range value, or a ball that does not land.
    ProductError
        A table a flight cannot use (a NaN point, alpha not spanning 0 to 90).
    """
    from .stages.trajectory import flight_lookup
    from .trajectory.flight import FlightError, flight_dataset, flight_summary, simulate_flight

    data, where = _table(table)
    lookup = flight_lookup(data, where, side_force=True)
    config = _kick(kick, initial)
    try:
        result = simulate_flight(config, lookup)
    except FlightError as exc:
        raise ConfigError(None, str(exc)) from None
    return Flight(config, flight_summary(result), flight_dataset(result, lookup))


def _rows(rows) -> KickTable:
    """A validated kicks table from a mapping of columns or a sequence of records."""
    if isinstance(rows, Mapping):
        header = list(rows)
        columns = [np.atleast_1d(np.asarray(rows[h], dtype=object)) for h in header]
        n = len(columns[0]) if columns else 0
        if any(len(c) != n for c in columns):
            raise ConfigError(None, "the columns of the kicks table have different lengths")
        records = [[_cell(c[k]) for c in columns] for k in range(n)]
    elif isinstance(rows, Sequence) and not isinstance(rows, (str, bytes)):
        header = list(dict.fromkeys(key for record in rows for key in record))
        missing = [k for k, record in enumerate(rows) if set(record) != set(header)]
        if missing:
            raise ConfigError(None, f"record {missing[0]} does not have every column ({', '.join(header)})")
        records = [[_cell(record[h]) for h in header] for record in rows]
    else:
        raise ConfigError(None, "kicks must be a mapping of columns or a sequence of records")
    return kick_table_from_rows(header, records, "<kicks>")


def _cell(value) -> str:
    if isinstance(value, (float, np.floating)):
        return repr(float(value)) if math.isfinite(value) else str(value)
    return str(value)


def fly_many(table: TableLike, rows, *, kick: KickLike = None, workers: int | None = None, scheduler: str | None = None) -> xr.Dataset:
    """Fly many kicks at once (the ``trajectory --kicks`` command's batch).

    Parameters
    ----------
    table : xarray.Dataset or path
    rows : mapping of columns, or sequence of records
        Columns of ``interfaces.md`` ("Many kicks"): ``name, speed_mps, elevation_deg, ...``;
        a missing column takes the value of ``kick``.
    kick : KickConfig, mapping, path or None, keyword-only
        The defaults (the paper's kick when None).
    workers, scheduler : keyword-only
        The engine, as the command line's ``--workers`` and ``--scheduler``.

    Returns
    -------
    xarray.Dataset
        Dimension ``kick``: the inputs echoed and ``hang_time_s, max_height_m,
        landing_x_m, landing_y_m, range_m, lateral_deviation_m, status``. A row with a bad
        value is not flown (status 4); one that does not land has status 1 to 3.
    """
    from .stages.trajectory import flight_lookup
    from .trajectory.products import fly_kick_table

    data, where = _table(table)
    flight_lookup(data, where)
    return fly_kick_table(data, _rows(rows), _kick(kick, {}), workers=workers, scheduler=scheduler)


@dataclass(frozen=True)
class Dispersion:
    """A Monte Carlo of a kick: ``samples`` is ``<name>_dispersion.nc``, ``summary`` its JSON."""

    samples: xr.Dataset
    summary: dict


def disperse(
    table: TableLike, kick: KickLike = None, *, samples: int | None = None, seed: int | None = None, workers: int | None = None, scheduler: str | None = None
) -> Dispersion:
    """The Monte Carlo dispersion of a kick (the ``dispersion`` command).

    Parameters
    ----------
    table : xarray.Dataset or path
        A complete table with standard errors (and, from a fitted calibration, its modes).
    kick : KickConfig, mapping, path or None
        With ``[spread]`` and ``[dispersion]``.
    samples, seed : int, optional, keyword-only
        Override ``[dispersion]``.
    """
    from .stages.trajectory import flight_lookup
    from .trajectory.dispersion import dispersion_dataset, dispersion_summary, run_dispersion

    data, where = _table(table)
    flight_lookup(data, where)
    config = _kick(kick, {})
    if samples is not None and not 2 <= samples <= 1_000_000:
        raise ConfigError(None, f"samples = {samples}: a dispersion needs 2 to 1000000 samples")
    result = run_dispersion(config, data, samples=samples, seed=seed, workers=workers, scheduler=scheduler)
    return Dispersion(dispersion_dataset(result), dispersion_summary(config.name, result))


def reduce_balance(
    raw: PathType, *, parameters: ReductionParameters = ReductionParameters(), workers: int | None = None, scheduler: str | None = None
) -> tuple[xr.Dataset, xr.Dataset]:
    """Reduce a campaign's balance logs in memory (the ``tables`` command, nothing written).

    Parameters
    ----------
    raw : path
        The campaign folder (``campaign.toml``, ``balance/``).

    Returns
    -------
    runs, table : xarray.Dataset
        The Datasets of ``balance/runs.nc`` and ``tables/coefficients.nc``. Runs that could
        not be reduced are in ``runs`` as rejected, with their reason.

    Raises
    ------
    RawDataError, ConfigError
        The campaign cannot be reduced at all.
    """
    from .stages.tables import reduce_tables

    _campaign(raw)
    result = reduce_tables(raw, parameters=parameters, workers=workers, scheduler=scheduler)
    return result.runs, result.table


def reduce_psp(raw: PathType, condition: str, *, parameters: PspParameters = PspParameters()) -> xr.Dataset:
    """Reduce one PSP condition in memory (the ``psp`` command's product for it).

    Parameters
    ----------
    raw : path
        The campaign folder.
    condition : str
        The condition's folder name under ``psp/conditions`` (e.g. ``"a90_s60"``).

    Returns
    -------
    xarray.Dataset
        The Dataset of ``psp/<condition>.nc``.

    Raises
    ------
    RawDataError
        No such condition, or the campaign's shared PSP inputs are unusable.
    ReductionError
        The condition cannot be reduced (the ``psp`` command's line for it).
    """
    from .psp.campaign import prepare_psp_campaign, reduce_condition_job

    raw = _campaign(raw)
    folder = raw / "psp" / "conditions" / str(condition)
    if not folder.is_dir():
        raise RawDataError(folder, "no such PSP condition")
    outcome = reduce_condition_job(prepare_psp_campaign(raw, parameters).job(folder))
    if outcome.dataset is None:
        raise ReductionError(outcome.failure or f"{folder}: not reduced")
    return outcome.dataset


def _campaign(raw: PathType) -> Path:
    raw = Path(raw)
    if not raw.is_dir():
        raise RawDataError(raw, "no such campaign folder" if not raw.exists() else "is not a folder")
    return raw
