"""The contract between the balance and trajectory stages: the alpha-sigma table.

:func:`build_coefficient_table` turns per-run results into the gridded table of
``interfaces.md``; :func:`validate_coefficient_table` is what a reader checks.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from .balance.products import COEFFICIENT_LONG_NAMES
from .balance.reduce import COEFFICIENT_NAMES, FLAG_REJECTED

TABLE_VARIABLES = COEFFICIENT_NAMES


def build_coefficient_table(
    runs: xr.Dataset, *, reference_area_m2, reference_length_m, diameter_m, decimals=3, planned_attitudes_deg=None, calibration_modes=None
) -> xr.Dataset:
    """Grid the valid runs onto the ``(alpha, sigma)`` table.

    The grid is every attitude that was acquired (rejected runs included) plus
    ``planned_attitudes_deg`` (e.g. those of the wind-off runs, so that an attitude whose
    wind-on file is unreadable still has its row and column): a point without a valid run
    is NaN, never filled. Repeats at one attitude are combined by their inverse-variance
    weighted mean.

    Parameters
    ----------
    runs : xarray.Dataset
        The per-run product (:func:`pipeline.balance.products.runs_dataset`).
    reference_area_m2, reference_length_m, diameter_m : float
        ``S``, ``l`` and the Reynolds-number length. [m^2, m, m]
    decimals : int
        Attitudes are rounded to this many decimals [deg] before gridding.
    calibration_modes : (run, 4, m) array_like, optional
        Each run's change of ``CD CL CY CM`` per standard mode of a fitted calibration's
        error (:mod:`pipeline.balance.uncertainty`); gridded with each coefficient's own
        weights into ``calibration_modes`` (alpha, sigma, coefficient, calibration_mode),
        an error common to the whole table, and ``<name>_calibration_std_error``.
    """
    alpha = np.round(runs["alpha"].values.astype(float), decimals)
    sigma = np.round(runs["sigma"].values.astype(float), decimals) % 360.0
    # A run whose attitude could not be read (an unreadable file, kept in runs.nc as
    # rejected) has no place on the grid.
    located = np.isfinite(alpha) & np.isfinite(sigma)
    valid = ((runs["flags"].values.astype(int) & FLAG_REJECTED) == 0) & located
    planned = np.asarray(planned_attitudes_deg if planned_attitudes_deg is not None else np.zeros((0, 2)), dtype=float).reshape(-1, 2)
    alpha_grid = np.unique(np.concatenate([alpha[located], np.round(planned[:, 0], decimals)]))
    sigma_grid = np.unique(np.concatenate([sigma[located], np.round(planned[:, 1], decimals) % 360.0]))
    ia = np.minimum(np.searchsorted(alpha_grid, np.where(located, alpha, alpha_grid[0])), alpha_grid.size - 1)
    js = np.minimum(np.searchsorted(sigma_grid, np.where(located, sigma, sigma_grid[0])), sigma_grid.size - 1)
    shape = (alpha_grid.size, sigma_grid.size)
    ds = xr.Dataset(
        coords={
            "alpha": ("alpha", alpha_grid, {"long_name": "angle of attack", "units": "degree"}),
            "sigma": ("sigma", sigma_grid, {"long_name": "lace angle", "units": "degree"}),
        }
    )
    count = np.zeros(shape, dtype=np.int32)
    np.add.at(count, (ia[valid], js[valid]), 1)
    if calibration_modes is not None:
        gridded_modes = np.full(shape + (4, np.asarray(calibration_modes).shape[-1]), np.nan)
    for name in COEFFICIENT_NAMES + ("reynolds_number",):
        values = runs[name].values.astype(float)
        if name == "reynolds_number":
            weights = np.ones_like(values)
        else:
            se = runs[f"{name}_std_error"].values.astype(float)
            weights = 1.0 / np.maximum(se, 1e-12) ** 2
        ok = valid & np.isfinite(values) & np.isfinite(weights)
        wsum = np.zeros(shape)
        vsum = np.zeros(shape)
        np.add.at(wsum, (ia[ok], js[ok]), weights[ok])
        np.add.at(vsum, (ia[ok], js[ok]), weights[ok] * values[ok])
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = np.where(wsum > 0, vsum / wsum, np.nan)
        if calibration_modes is not None and name != "reynolds_number":
            c = COEFFICIENT_NAMES.index(name)
            per_run = np.asarray(calibration_modes, dtype=float)[:, c, :]
            msum = np.zeros(shape + (per_run.shape[1],))
            good = ok & np.isfinite(per_run).all(axis=1)
            np.add.at(msum, (ia[good], js[good]), weights[good, None] * per_run[good])
            with np.errstate(invalid="ignore", divide="ignore"):
                gridded_modes[..., c, :] = np.where(wsum[..., None] > 0, msum / wsum[..., None], np.nan)
        if name == "reynolds_number":
            ds[name] = (("alpha", "sigma"), mean, {"long_name": "Reynolds number based on the ball diameter", "units": "1"})
            continue
        with np.errstate(divide="ignore"):
            se_mean = np.where(wsum > 0, 1.0 / np.sqrt(wsum), np.nan)
        ds[name] = (
            ("alpha", "sigma"),
            mean,
            {"long_name": COEFFICIENT_LONG_NAMES[name], "units": "1", "ancillary_variables": f"{name}_std_error"},
        )
        ds[f"{name}_std_error"] = (
            ("alpha", "sigma"),
            se_mean,
            {"long_name": f"standard error of the mean {COEFFICIENT_LONG_NAMES[name]}", "units": "1"},
        )
    ds["run_count"] = (("alpha", "sigma"), count, {"long_name": "valid wind-on runs averaged", "units": "1"})
    if calibration_modes is not None:
        # The coefficient dimension has no coordinate variable (CF checkers expect numeric,
        # monotonic coordinates); its order is in the variable's attributes.
        ds = ds.assign_coords(
            calibration_mode=(
                "calibration_mode",
                np.arange(gridded_modes.shape[-1], dtype=np.int32),
                {"long_name": "independent standard mode of the fitted calibration's error"},
            ),
        )
        ds["calibration_modes"] = (
            ("alpha", "sigma", "coefficient", "calibration_mode"),
            gridded_modes,
            {
                "long_name": "change of each coefficient per unit standard normal mode of the calibration error (common to every point)",
                "units": "1",
                "coefficient_order": " ".join(COEFFICIENT_NAMES),
                "comment": "coefficient error = sum over modes of calibration_modes * w, w ~ N(0, 1) drawn once for the whole table (pipeline.balance.uncertainty)",
            },
        )
        for c, name in enumerate(COEFFICIENT_NAMES):
            ds[f"{name}_calibration_std_error"] = (
                ("alpha", "sigma"),
                np.sqrt(np.sum(gridded_modes[..., c, :] ** 2, axis=-1)),
                {"long_name": f"standard error of {COEFFICIENT_LONG_NAMES[name]} from the fitted calibration (common to every point)", "units": "1"},
            )
    ds.attrs.update(
        {
            "reference_area_m2": float(reference_area_m2),
            "reference_length_m": float(reference_length_m),
            "diameter_m": float(diameter_m),
            "symmetry_note": (
                "measured for alpha in [0, 90]; for alpha > 90 read at (180 - alpha, -sigma) with "
                "CL, CY, CM sign-reversed (conventions.md); never forced symmetric"
            ),
            "moment_reference": "ball centre",
        }
    )
    return ds


def validate_coefficient_table(ds: xr.Dataset) -> list[str]:
    """Problems that make a table unusable by the trajectory stage (empty list: fine)."""
    problems = []
    for name in ("alpha", "sigma"):
        if name not in ds.coords:
            problems.append(f"coordinate '{name}' is missing")
    for name in TABLE_VARIABLES:
        if name not in ds.data_vars:
            problems.append(f"variable '{name}' is missing")
        elif ds[name].dims != ("alpha", "sigma"):
            problems.append(f"variable '{name}' has dimensions {ds[name].dims}, expected ('alpha', 'sigma')")
    if problems:
        return problems
    alpha, sigma = ds["alpha"].values.astype(float), ds["sigma"].values.astype(float)
    if alpha.size < 2 or np.any(np.diff(alpha) <= 0):
        problems.append("alpha is not strictly ascending (at least two values)")
    elif alpha[0] < 0 or alpha[-1] > 90:
        problems.append("alpha leaves [0, 90]")
    if sigma.size < 2 or np.any(np.diff(sigma) <= 0):
        problems.append("sigma is not strictly ascending (at least two values)")
    elif sigma[0] < 0 or sigma[-1] >= 360:
        problems.append("sigma leaves [0, 360)")
    for key in ("reference_area_m2", "reference_length_m"):
        value = ds.attrs.get(key)
        try:
            ok = value is not None and float(value) > 0
        except (TypeError, ValueError):
            ok = False
        if not ok:
            problems.append(f"attribute '{key}' is missing or not positive")
    return problems
