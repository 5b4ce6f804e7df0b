"""Per-run results -> the ``runs.nc`` Dataset (CF attributes)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import xarray as xr

from .reduce import COEFFICIENT_NAMES, FLAG_CAPACITY, FLAG_MEANINGS, FLAG_REJECTED, FLAG_SPIKES, FLAG_ZERO_EXTRAPOLATED

COEFFICIENT_LONG_NAMES = {
    "CD": "drag coefficient",
    "CL": "lift coefficient",
    "CY": "side force coefficient",
    "CM": "pitching moment coefficient about the ball centre",
}


@dataclass
class RunRecord:
    """Everything the product keeps of one wind-on run (reduced or rejected)."""

    run_id: str
    wind_off_run: str
    alpha_deg: float
    sigma_deg: float
    start_s: float
    flags: int = 0
    reason: str = ""
    q_pa: float = np.nan
    p_atm_pa: float = np.nan
    t_air_k: float = np.nan
    density_kg_m3: float = np.nan
    speed_mps: float = np.nan
    reynolds_number: float = np.nan
    coefficients: np.ndarray = field(default_factory=lambda: np.full(4, np.nan))
    coefficients_se: np.ndarray = field(default_factory=lambda: np.full(4, np.nan))
    loads: np.ndarray = field(default_factory=lambda: np.full(6, np.nan))
    loads_se: np.ndarray = field(default_factory=lambda: np.full(6, np.nan))
    spikes: int = 0
    iterations: int = 0


def _std_error_attrs(name: str, long_name: str, units: str) -> dict:
    return {"long_name": f"standard error of the mean {long_name}", "units": units}


def runs_dataset(records: list[RunRecord], zero_times_s, zero_outputs_mvv, zero_run_ids, spectrum=None) -> xr.Dataset:
    """Assemble the per-run product.

    Parameters
    ----------
    records : list of RunRecord
        Wind-on runs in acquisition order.
    zero_times_s, zero_outputs_mvv, zero_run_ids
        The no-load acquisitions: mid-times [s since epoch], mean outputs (k, 6) [mV/V], ids.
    spectrum : dict, optional
        ``frequency_hz`` (m,), ``psd`` (4, m) of D, L, Y, M [N^2/Hz or N^2 m^2/Hz], ``run_id``.
    """
    n = len(records)
    time_units = "seconds since 1970-01-01 00:00:00"
    ds = xr.Dataset(
        coords={
            "run": ("run", np.arange(n, dtype=np.int32), {"long_name": "wind-on run index"}),
            "component": ("component", np.arange(3, dtype=np.int32), {"long_name": "tunnel axis index (0 x_t, 1 y_t, 2 z_t)"}),
        }
    )
    ds["run_id"] = ("run", np.array([r.run_id for r in records], dtype=object), {"long_name": "run identifier"})
    ds["wind_off_run_id"] = (
        "run",
        np.array([r.wind_off_run for r in records], dtype=object),
        {"long_name": "run identifier of the wind-off tare"},
    )
    ds["alpha"] = ("run", np.array([r.alpha_deg for r in records]), {"long_name": "angle of attack", "units": "degree"})
    ds["sigma"] = ("run", np.array([r.sigma_deg for r in records]), {"long_name": "lace angle", "units": "degree"})
    ds["start_time"] = (
        "run",
        np.array([r.start_s for r in records]),
        {"long_name": "time of the first sample", "standard_name": "time", "units": time_units, "calendar": "standard"},
    )
    scalar = {
        "dynamic_pressure": ("q_pa", "mean free-stream dynamic pressure", "Pa"),
        "barometric_pressure": ("p_atm_pa", "barometric pressure", "Pa"),
        "air_temperature": ("t_air_k", "air temperature", "K"),
        "air_density": ("density_kg_m3", "free-stream air density", "kg m-3"),
        "speed": ("speed_mps", "free-stream speed from the dynamic pressure", "m s-1"),
        "reynolds_number": ("reynolds_number", "Reynolds number based on the ball diameter", "1"),
    }
    for name, (attr, long_name, units) in scalar.items():
        ds[name] = ("run", np.array([getattr(r, attr) for r in records], dtype=float), {"long_name": long_name, "units": units})
    for k, coef in enumerate(COEFFICIENT_NAMES):
        ds[coef] = (
            "run",
            np.array([r.coefficients[k] for r in records], dtype=float),
            {"long_name": COEFFICIENT_LONG_NAMES[coef], "units": "1", "ancillary_variables": f"{coef}_std_error"},
        )
        ds[f"{coef}_std_error"] = (
            "run",
            np.array([r.coefficients_se[k] for r in records], dtype=float),
            _std_error_attrs(coef, COEFFICIENT_LONG_NAMES[coef], "1"),
        )
    loads = np.array([r.loads for r in records], dtype=float).reshape(n, 6)
    loads_se = np.array([r.loads_se for r in records], dtype=float).reshape(n, 6)
    ds["aerodynamic_force"] = (
        ("run", "component"),
        loads[:, :3],
        {"long_name": "aerodynamic force on the ball, tunnel axes", "units": "N", "ancillary_variables": "aerodynamic_force_std_error"},
    )
    ds["aerodynamic_force_std_error"] = (("run", "component"), loads_se[:, :3], _std_error_attrs("", "aerodynamic force", "N"))
    ds["aerodynamic_moment"] = (
        ("run", "component"),
        loads[:, 3:],
        {
            "long_name": "aerodynamic moment about the ball centre, tunnel axes",
            "units": "N m",
            "ancillary_variables": "aerodynamic_moment_std_error",
        },
    )
    ds["aerodynamic_moment_std_error"] = (("run", "component"), loads_se[:, 3:], _std_error_attrs("", "aerodynamic moment", "N m"))
    ds["flags"] = (
        "run",
        np.array([r.flags for r in records], dtype=np.int8),
        {
            "long_name": "run quality flags",
            "flag_masks": np.array([FLAG_CAPACITY, FLAG_ZERO_EXTRAPOLATED, FLAG_SPIKES, FLAG_REJECTED], dtype=np.int8),
            "flag_meanings": FLAG_MEANINGS,
        },
    )
    ds["rejection_reason"] = ("run", np.array([r.reason for r in records], dtype=object), {"long_name": "why the run was rejected"})
    ds["spike_count"] = ("run", np.array([r.spikes for r in records], dtype=np.int32), {"long_name": "samples replaced as spikes", "units": "1"})
    ds["calibration_iterations"] = (
        "run",
        np.array([r.iterations for r in records], dtype=np.int32),
        {"long_name": "AIAA R-091 iterations to convergence (wind-on record)", "units": "1"},
    )
    ds = ds.assign_coords(
        zero_run=("zero_run", np.arange(len(zero_run_ids), dtype=np.int32), {"long_name": "no-load acquisition index"}),
        channel=("channel", np.arange(6, dtype=np.int32), {"long_name": "bridge channel index"}),
    )
    ds["channel_name"] = ("channel", np.array([f"B{k + 1}" for k in range(6)], dtype=object), {"long_name": "bridge channel"})
    ds["zero_run_id"] = ("zero_run", np.array(list(zero_run_ids), dtype=object), {"long_name": "run identifier of the no-load acquisition"})
    ds["zero_time"] = (
        "zero_run",
        np.asarray(zero_times_s, dtype=float),
        {"long_name": "mid-time of the no-load acquisition", "standard_name": "time", "units": time_units, "calendar": "standard"},
    )
    ds["zero_output"] = (
        ("zero_run", "channel"),
        np.asarray(zero_outputs_mvv, dtype=float).reshape(-1, 6),
        {"long_name": "electrical zero of the bridge (mean no-load output)", "units": "mV/V"},
    )
    if spectrum is not None:
        ds = ds.assign_coords(frequency=("frequency", spectrum["frequency_hz"], {"long_name": "frequency", "units": "Hz"}))
        psd_units = {"D": "N2 Hz-1", "L": "N2 Hz-1", "Y": "N2 Hz-1", "M": "N2 m2 Hz-1"}
        for k, name in enumerate(("D", "L", "Y", "M")):
            ds[f"psd_{name}"] = (
                "frequency",
                spectrum["psd"][k],
                {"long_name": f"power spectral density of {name} in wind-on run {spectrum['run_id']}", "units": psd_units[name]},
            )
        ds.attrs["spectrum_run_id"] = spectrum["run_id"]
    return ds
