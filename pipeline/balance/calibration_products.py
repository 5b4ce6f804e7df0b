"""The calibration products: ``calibration_fit.nc`` (per load point) as an xarray Dataset."""

from __future__ import annotations

import numpy as np
import xarray as xr

from .calibration_fit import LOAD_NAMES, TERM_NAMES

_UNITS = ("N", "N", "N", "N m", "N m", "N m")


def calibration_fit_dataset(resolved) -> xr.Dataset:
    """Per load point: applied and recovered loads, residuals, flags; per bridge the terms.

    Parameters
    ----------
    resolved : pipeline.balance.campaign.ResolvedCalibration
        With a loading schedule (``loadings`` and ``judged`` set).
    """
    loadings, judged, used = resolved.loadings, resolved.judged, resolved.used
    m = loadings.loads.shape[0]
    ds = xr.Dataset(
        coords={
            "point": ("point", np.arange(m, dtype=np.int32), {"long_name": "load point index (row order of loadings.csv)"}),
            "component": ("component", np.arange(6, dtype=np.int32), {"long_name": "load component index (0 Fx, 1 Fy, 2 Fz, 3 Mx, 4 My, 5 Mz; balance axes)"}),
            "channel": ("channel", np.arange(6, dtype=np.int32), {"long_name": "bridge index"}),
        }
    )
    ds["component_name"] = ("component", np.array(LOAD_NAMES, dtype=object), {"long_name": "load component"})
    ds["component_units"] = ("component", np.array(_UNITS, dtype=object), {"long_name": "units of the load component"})
    ds["channel_name"] = ("channel", np.array(used.channels, dtype=object), {"long_name": "bridge channel"})
    ds["capacity"] = ("component", used.capacity.astype(float), {"long_name": "rated load of the component (N or N m, see component_units)", "units": "1"})
    ds["series"] = ("point", np.array(loadings.series, dtype=object), {"long_name": "calibration-rig series (one set-up)"})
    ds["row"] = ("point", loadings.row.astype(np.int32), {"long_name": "line number in loadings.csv"})
    ds["check"] = (
        "point",
        loadings.check.astype(np.int8),
        {"long_name": "check load (kept out of the fit)", "flag_values": np.array([0, 1], dtype=np.int8), "flag_meanings": "fit_point check_point"},
    )
    ds["outlier"] = (
        "point",
        judged.outlier.astype(np.int8),
        {
            "long_name": "output residual beyond the outlier limit (kept in the fit, reported)",
            "flag_values": np.array([0, 1], dtype=np.int8),
            "flag_meanings": "normal outlier",
        },
    )
    ds["applied_load"] = (
        ("point", "component"),
        loadings.loads,
        {"long_name": "load applied by the rig, balance axes (N or N m, see component_units)", "units": "1"},
    )
    ds["recovered_load"] = (
        ("point", "component"),
        judged.recovered,
        {"long_name": "load recovered from the outputs by the calibration (same inversion as the tables; N or N m)", "units": "1"},
    )
    ds["load_residual"] = (
        ("point", "component"),
        judged.residual_pct,
        {"long_name": "recovered minus applied load in percent of capacity", "units": "percent"},
    )
    ds["output"] = (("point", "channel"), resolved.outputs, {"long_name": "bridge output relative to its series' zero-load mean", "units": "mV/V"})
    ds["output_residual"] = (
        ("point", "channel"),
        judged.output_residual_mvv,
        {"long_name": "output minus the forward model at the applied loads", "units": "mV/V"},
    )
    ds["two_sigma_fit"] = (
        "component",
        judged.two_sigma_fit_pct,
        {"long_name": "twice the RMS load residual over the fit points, percent of capacity", "units": "percent"},
    )
    ds["two_sigma_check"] = (
        "component",
        judged.two_sigma_check_pct,
        {"long_name": "twice the RMS load residual over the check points, percent of capacity", "units": "percent"},
    )
    if resolved.fit is not None:
        bridges = resolved.fit.bridges
        ds = ds.assign_coords(term=("term", np.arange(27, dtype=np.int32), {"long_name": "forward-model term index (6 linear, then the 21 products of H)"}))
        ds["term_name"] = ("term", np.array(TERM_NAMES, dtype=object), {"long_name": "forward-model term"})
        ds["term_kept"] = (
            ("channel", "term"),
            np.array([b.kept for b in bridges], dtype=np.int8),
            {"long_name": "term kept in the bridge's model", "flag_values": np.array([0, 1], dtype=np.int8), "flag_meanings": "dropped kept"},
        )
        ds["coefficient"] = (
            ("channel", "term"),
            np.array([b.coefficients for b in bridges]),
            {"long_name": "fitted coefficient (mV/V per unit load or product of loads; 0 where dropped)", "units": "1"},
        )
        ds["coefficient_std_error"] = (
            ("channel", "term"),
            np.array([b.standard_errors for b in bridges]),
            {"long_name": "standard error of the fitted coefficient (NaN where dropped)", "units": "1"},
        )
        ds["coefficient_t"] = (
            ("channel", "term"),
            np.array([b.t_values for b in bridges]),
            {"long_name": "t statistic of the coefficient (scaled to capacity)", "units": "1"},
        )
        ds["variance_inflation"] = (
            ("channel", "term"),
            np.array([b.vif for b in bridges]),
            {"long_name": "variance inflation factor of the term in the final model", "units": "1"},
        )
        ds["drop_reason"] = (
            ("channel", "term"),
            np.array([[b.dropped.get(j, "") for j in range(27)] for b in bridges], dtype=object),
            {"long_name": "why the term was dropped (empty: kept)"},
        )
        ds["coefficient_covariance"] = (
            ("channel", "term", "term_other"),
            np.array([b.covariance for b in bridges]),
            {"long_name": "covariance of the bridge's fitted coefficients (0 where dropped)", "units": "1"},
        )
        ds["residual_std"] = (
            "channel",
            np.array([b.residual_std_mvv for b in bridges]),
            {"long_name": "residual standard deviation of the bridge's fit", "units": "mV/V"},
        )
    return ds
