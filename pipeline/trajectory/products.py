"""Batch products: the ``--kicks`` table of outcomes and the spin-rate x roll sweep."""

from __future__ import annotations

import warnings

import numpy as np
import xarray as xr

from ..config import KickConfig
from .aerodynamics import CoefficientLookup
from .batch import fly_kicks, spin_sweep_arrays
from .integrator import STATUS_MEANINGS, BatchOutcome, KickArrays, kick_arrays

#: Status of a ``--kicks`` row whose values were refused (never flown).
INVALID_ROW = 4
KICK_STATUS_MEANINGS = {**STATUS_MEANINGS, INVALID_ROW: "the row's values were refused"}

_INPUT_ATTRS = {
    "x_m": ("initial X_E of the ball centre", "m"),
    "y_m": ("initial Y_E of the ball centre", "m"),
    "z_m": ("initial Z_E of the ball centre (down)", "m"),
    "speed_mps": ("initial speed", "m s-1"),
    "elevation_deg": ("initial flight-path angle above the horizontal", "degree"),
    "azimuth_deg": ("initial azimuth of the velocity from X_E toward Y_E", "degree"),
    "spin_rev_s": ("initial spin rate", "s-1"),
    "spin_elevation_deg": ("elevation of the initial angular velocity", "degree"),
    "spin_azimuth_deg": ("azimuth of the initial angular velocity", "degree"),
    "yaw_deg": ("initial yaw Psi0", "degree"),
    "pitch_deg": ("initial pitch Theta0", "degree"),
    "roll_deg": ("initial roll Phi0", "degree"),
    "mass_kg": ("ball mass", "kg"),
    "inertia_longitudinal_kg_m2": ("longitudinal moment of inertia", "kg m2"),
    "inertia_transverse_kg_m2": ("transverse moment of inertia", "kg m2"),
    "density_kg_m3": ("air density", "kg m-3"),
    "gravity_mps2": ("gravitational acceleration", "m s-2"),
    "wind_x_mps": ("steady wind, X_E component", "m s-1"),
    "wind_y_mps": ("steady wind, Y_E component", "m s-1"),
    "wind_z_mps": ("steady wind, Z_E component", "m s-1"),
}


_FLAG_NAMES = {0: "landed", 1: "not_landed_in_time_limit", 2: "starts_on_or_below_ground", 3: "non_finite_state", INVALID_ROW: "invalid_row"}


def status_attrs(codes=tuple(_FLAG_NAMES)) -> dict:
    """CF flag attributes of a ``status`` variable holding the outcome ``codes``."""
    codes = sorted(codes)
    return {
        "long_name": "outcome of the flight",
        "flag_values": np.array(codes, dtype=np.int8),
        "flag_meanings": " ".join(_FLAG_NAMES[k] for k in codes),
    }


def outcome_variables(ds: xr.Dataset, kicks: KickArrays, outcome: BatchOutcome, dim: str) -> None:
    """Add the per-kick outcomes of interfaces.md ("Many kicks") to ``ds`` along ``dim``."""

    def add(name, values, long_name, units):
        ds[name] = (dim, np.asarray(values, dtype=float), {"long_name": long_name, "units": units})

    add("hang_time_s", outcome.hang_time_s, "time until the ball centre returns to Z_E = 0", "s")
    add("max_height_m", outcome.max_height_m, "largest height of the ball centre", "m")
    add("apex_time_s", outcome.apex_time_s, "time of the largest height", "s")
    add("landing_x_m", outcome.landing_x_m, "X_E of the ball centre at landing", "m")
    add("landing_y_m", outcome.landing_y_m, "Y_E of the ball centre at landing", "m")
    add("range_m", outcome.landing_x_m - kicks.x_m, "X_E change from the kick point at landing", "m")
    add("lateral_deviation_m", outcome.landing_y_m - kicks.y_m, "Y_E change from the kick point at landing", "m")


def kick_table_dataset(names, kicks: KickArrays, outcome: BatchOutcome, status: np.ndarray) -> xr.Dataset:
    """The ``<csv stem>.nc`` product: dimension ``kick``, inputs echoed, outcomes, status."""
    ds = xr.Dataset(coords={"kick": ("kick", np.arange(kicks.n, dtype=np.int32), {"long_name": "row of the kicks table (0 the first)"})})
    ds["name"] = ("kick", np.array(names, dtype=object), {"long_name": "kick name"})
    for column, (long_name, units) in _INPUT_ATTRS.items():
        ds[column] = ("kick", getattr(kicks, column), {"long_name": long_name, "units": units})
    outcome_variables(ds, kicks, outcome, "kick")
    ds["status"] = ("kick", np.asarray(status, dtype=np.int8), status_attrs())
    return ds


def fly_kick_table(table: xr.Dataset, rows, defaults: KickConfig, *, workers=None, scheduler=None, progress=None) -> xr.Dataset:
    """Fly the valid rows of a validated kicks table (:class:`pipeline.config.KickTable`).

    Returns the ``<csv stem>.nc`` Dataset (without provenance); a refused row has status 4
    and NaN outcomes.
    """
    kicks = kick_arrays(rows.columns, len(rows.names), defaults)
    valid = np.flatnonzero(rows.valid)
    lookup = CoefficientLookup.from_table(table, side_force=defaults.simulation.side_force)
    outcome = fly_kicks(kicks.take(valid), lookup, max_time_s=defaults.simulation.max_time_s, workers=workers, scheduler=scheduler, progress=progress)
    full = outcome.placed(valid, kicks.n)
    status = np.where(rows.valid, full.status, INVALID_ROW).astype(np.int8)
    return kick_table_dataset(rows.names, kicks, full, status)


def failure_lines(where, names, status) -> list[str]:
    """One line per kick that did not land (interfaces.md: also reported on stderr)."""
    return [f"{where}: kick '{names[k]}': {KICK_STATUS_MEANINGS[int(s)]}" for k, s in enumerate(status) if s not in (0, INVALID_ROW)]


def spin_sweep(kick: KickConfig, grid: CoefficientLookup, *, workers=None, scheduler=None, progress=None):
    """Lateral deviation, range and hang time over spin rate x roll angle.

    Every kick is flown twice, with the table as measured and with C_Y set to zero; the
    difference is the seam side force's own share of the lateral deviation.

    Parameters
    ----------
    kick : KickConfig
        The base kick and its ``[sweep]``.
    grid : CoefficientLookup
        One table, as measured (the C_Y = 0 copy is made here).

    Returns
    -------
    (xarray.Dataset, list of str)
        The sweep (NaN where a kick did not land) and one line per kick that failed.
    """
    spins, rolls = np.asarray(kick.sweep.spins_rev_s, dtype=float), np.asarray(kick.sweep.rolls_deg, dtype=float)
    shape = (spins.size, rolls.size)
    one = spin_sweep_arrays(kick, spins, rolls)
    both = KickArrays.concatenate([one, one])
    table = np.repeat(np.arange(2), one.n)
    outcome = fly_kicks(
        both, grid.with_and_without_side_force(), table=table, max_time_s=kick.simulation.max_time_s, workers=workers, scheduler=scheduler, progress=progress
    )
    failures = [
        f"spin sweep: kick at spin {both.spin_rev_s[k]:g} rev/s, roll {both.roll_deg[k]:g} deg "
        f"({'as measured' if table[k] == 0 else 'C_Y = 0'}): {STATUS_MEANINGS[int(outcome.status[k])]}"
        for k in np.flatnonzero(outcome.status != 0)
    ]

    def field(values, half):
        return np.asarray(values, dtype=float)[half * one.n : (half + 1) * one.n].reshape(shape)

    lateral = outcome.landing_y_m - both.y_m
    ds = xr.Dataset(
        coords={
            "spin_rate": ("spin_rate", spins, {"long_name": "initial spin rate", "units": "s-1", "comment": "revolutions per second"}),
            "roll": ("roll", rolls, {"long_name": "initial roll angle Phi0", "units": "degree"}),
        }
    )
    dims = ("spin_rate", "roll")
    ds["lateral_deviation"] = (dims, field(lateral, 0), {"long_name": "Y_E change from the kick point at landing", "units": "m"})
    ds["range"] = (dims, field(outcome.landing_x_m - both.x_m, 0), {"long_name": "X_E change from the kick point at landing", "units": "m"})
    ds["hang_time"] = (dims, field(outcome.hang_time_s, 0), {"long_name": "time until the ball centre returns to Z_E = 0", "units": "s"})
    ds["max_height"] = (dims, field(outcome.max_height_m, 0), {"long_name": "largest height of the ball centre", "units": "m"})
    ds["lateral_deviation_without_side_force"] = (dims, field(lateral, 1), {"long_name": "Y_E change at landing with C_Y set to zero", "units": "m"})
    ds["seam_lateral_deviation"] = (
        dims,
        field(lateral, 0) - field(lateral, 1),
        {"long_name": "share of the lateral deviation due to the seam side force", "units": "m"},
    )
    with warnings.catch_warnings():  # a row whose kicks all failed is NaN, and reported
        warnings.simplefilter("ignore", RuntimeWarning)
        spread = np.nanstd(ds["lateral_deviation"].values, axis=1)
    ds["lateral_deviation_std"] = ("spin_rate", spread, {"long_name": "standard deviation over roll of the lateral deviation", "units": "m"})
    ds["failed_kicks"] = ((), np.int32(len(failures)), {"long_name": "kicks of the sweep that did not land (NaN in the fields)", "units": "1"})
    return ds, failures
