"""Monte Carlo dispersion of a kick: its own spread and the tables' errors, to the landing.

Each sample draws the kick's initial values from ``N(nominal, [spread])`` and, with
``table_errors``, a table whose every grid point and coefficient is perturbed by
``N(0, standard error)`` independently (each point is a separate run, so its random error
is its own). The samples are flown by the batch integrator.

The landing variance is split by running each source alone with the same random numbers:
the kick's spread with the nominal table, and the perturbed tables with the nominal kick.
With small spreads the two shares add up to the total (the flight is nearly linear in
both); their sum against the total is reported too.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
import xarray as xr

from ..config import KickConfig
from .aerodynamics import CoefficientLookup
from .batch import fly_kicks
from .integrator import STATUS_MEANINGS, BatchOutcome, KickArrays, kick_arrays
from .products import outcome_variables, status_attrs

#: The drawn quantities: (kick-array column, [spread] field, component of a vector field).
SPREAD_COLUMNS = (
    ("speed_mps", "speed_mps", None),
    ("elevation_deg", "elevation_deg", None),
    ("azimuth_deg", "azimuth_deg", None),
    ("spin_rev_s", "spin_rev_s", None),
    ("spin_elevation_deg", "spin_elevation_deg", None),
    ("spin_azimuth_deg", "spin_azimuth_deg", None),
    ("yaw_deg", "yaw_deg", None),
    ("pitch_deg", "pitch_deg", None),
    ("roll_deg", "roll_deg", None),
    ("wind_x_mps", "wind_mps", 0),
    ("wind_y_mps", "wind_mps", 1),
    ("wind_z_mps", "wind_mps", 2),
)
_NON_NEGATIVE = ("speed_mps", "spin_rev_s")

#: chi-square quantile with 2 degrees of freedom at 95 %: ``-2 ln(0.05)``.
CHI2_95_2DOF = -2.0 * math.log(0.05)


def _nominal(kick: KickConfig) -> dict:
    ini, wind = kick.initial, kick.air.wind_mps
    values = {name: getattr(ini, name) for name, _, component in SPREAD_COLUMNS if component is None}
    values.update({"wind_x_mps": wind[0], "wind_y_mps": wind[1], "wind_z_mps": wind[2]})
    return values


def _sigmas(kick: KickConfig) -> np.ndarray:
    spread = kick.spread
    return np.array([getattr(spread, field) if component is None else getattr(spread, field)[component] for _, field, component in SPREAD_COLUMNS])


def drawn_kicks(kick: KickConfig, z: np.ndarray, *, scale: float = 1.0, fixed: dict | None = None) -> KickArrays:
    """Kicks ``nominal + scale * spread * z`` (``z`` an ``(n, 12)`` array of standard normals).

    Speed and spin rate are kept non-negative (a drawn negative value becomes 0). ``fixed``
    sets columns to given values instead (the spin study).
    """
    n = z.shape[0]
    nominal, sigma = _nominal(kick), _sigmas(kick) * scale
    columns = {}
    for k, (name, _, _) in enumerate(SPREAD_COLUMNS):
        values = nominal[name] + sigma[k] * z[:, k]
        columns[name] = np.maximum(values, 0.0) if name in _NON_NEGATIVE else values
    for name, value in (fixed or {}).items():
        columns[name] = np.full(n, float(value))
    return kick_arrays(columns, n, kick)


def table_standard_errors(table: xr.Dataset) -> np.ndarray:
    """``CD, CL, CY, CM`` standard errors of a coefficient table, ``(n_alpha, n_sigma, 4)``."""
    return np.stack([table[f"{name}_std_error"].values for name in ("CD", "CL", "CY", "CM")], axis=-1).astype(float)


def calibration_modes(table: xr.Dataset) -> np.ndarray | None:
    """The table's common calibration error modes ``(n_alpha, n_sigma, 4, m)``, if it has them."""
    if "calibration_modes" not in table:
        return None
    return table["calibration_modes"].transpose("alpha", "sigma", "coefficient", "calibration_mode").values.astype(float)


def perturbed_tables(table: xr.Dataset, perturbations, *, side_force: bool = True) -> CoefficientLookup:
    """The nominal table (index 0) followed by ``nominal + p`` for each ``p`` of
    ``perturbations`` (``(n, n_alpha, n_sigma, 4)`` arrays, concatenated in order)."""
    nominal = np.stack([table[name].values for name in ("CD", "CL", "CY", "CM")], axis=-1).astype(float)
    stack = np.concatenate([nominal[None], *(nominal[None] + p for p in perturbations)])
    return CoefficientLookup.from_stack(
        table["alpha"].values,
        table["sigma"].values,
        stack,
        reference_area_m2=float(table.attrs["reference_area_m2"]),
        reference_length_m=float(table.attrs["reference_length_m"]),
        side_force=side_force,
    )


@dataclass(frozen=True)
class LandingStatistics:
    """Mean, covariance and 95 % ellipse of the landing points, hang time and height."""

    n_landed: int
    mean_m: np.ndarray
    cov_m2: np.ndarray
    hang_mean_s: float
    hang_std_s: float
    height_mean_m: float
    height_std_m: float

    @property
    def ellipse95(self) -> dict:
        """Semi-axes [m] and the major axis' angle from X_E toward Y_E [deg] of the 95 % ellipse."""
        values, vectors = np.linalg.eigh(self.cov_m2)
        values = np.clip(values, 0.0, None)
        major = vectors[:, 1]
        angle = math.degrees(math.atan2(major[1], major[0]))
        angle = (angle + 90.0) % 180.0 - 90.0  # an axis, not a direction
        return {
            "semi_major": float(np.sqrt(values[1] * CHI2_95_2DOF)),
            "semi_minor": float(np.sqrt(values[0] * CHI2_95_2DOF)),
            "angle_deg": float(angle),
        }


def landing_statistics(outcome: BatchOutcome) -> LandingStatistics:
    """Statistics over the samples that landed."""
    ok = outcome.status == 0
    xy = np.column_stack([outcome.landing_x_m[ok], outcome.landing_y_m[ok]])
    with warnings.catch_warnings():  # one landed sample: the spread is undefined (NaN)
        warnings.simplefilter("ignore", RuntimeWarning)
        cov = np.cov(xy, rowvar=False, ddof=1) if xy.shape[0] > 1 else np.full((2, 2), np.nan)
        return LandingStatistics(
            int(ok.sum()),
            xy.mean(axis=0),
            np.atleast_2d(cov),
            float(np.mean(outcome.hang_time_s[ok])),
            float(np.std(outcome.hang_time_s[ok], ddof=1)) if ok.sum() > 1 else float("nan"),
            float(np.mean(outcome.max_height_m[ok])),
            float(np.std(outcome.max_height_m[ok], ddof=1)) if ok.sum() > 1 else float("nan"),
        )


@dataclass(frozen=True)
class DispersionResult:
    """The samples and their outcomes: all sources, each alone, and the spin study.

    ``tables_only`` has both table errors (each point's random error and, when the table
    carries ``calibration_modes``, the calibration's common error); ``random_only`` and
    ``calibration_only`` each of them alone (None when the table has no modes).
    """

    kicks: KickArrays
    total: BatchOutcome
    spread_only: BatchOutcome | None
    tables_only: BatchOutcome | None
    random_only: BatchOutcome | None
    calibration_only: BatchOutcome | None
    spin_rates: np.ndarray
    spin_lateral: np.ndarray  # (n_spin, m) lateral deviation, tables as measured
    spin_lateral_no_cy: np.ndarray  # (n_spin, m) with C_Y = 0
    samples: int
    seed: int
    table_errors: bool
    error_scale: float


def run_dispersion(
    kick: KickConfig,
    table: xr.Dataset,
    *,
    samples: int | None = None,
    seed: int | None = None,
    table_errors: bool | None = None,
    error_scale: float = 1.0,
    spin_study: bool = True,
    workers=None,
    scheduler=None,
    progress=None,
) -> DispersionResult:
    """Fly the Monte Carlo of a kick (``kick.spread``, ``kick.dispersion``).

    Parameters
    ----------
    kick : KickConfig
    table : xarray.Dataset
        A complete coefficient table with ``*_std_error``.
    samples, seed, table_errors : optional, keyword-only
        Override ``kick.dispersion``.
    error_scale : float, keyword-only
        Multiplies every standard error of the table (1: as measured).
    spin_study : bool, keyword-only
        Also fly ``spin_study_samples`` draws at each spin rate of ``kick.sweep``, with the
        nominal table and with C_Y set to zero.
    workers, scheduler, progress : keyword-only
        As :func:`pipeline.trajectory.batch.fly_kicks`.
    """
    settings = kick.dispersion
    n = int(samples if samples is not None else settings.samples)
    seed = int(seed if seed is not None else settings.seed)
    with_tables = bool(settings.table_errors if table_errors is None else table_errors)
    rng = np.random.default_rng(seed)
    z_kick = rng.standard_normal((n, len(SPREAD_COLUMNS)))
    shape = table["CD"].shape
    modes = calibration_modes(table) if with_tables else None
    perturbations = []
    if with_tables:
        # Each point's own random error, then the calibration's error common to all points.
        random_part = error_scale * table_standard_errors(table)[None] * rng.standard_normal((n, *shape, 4))
        perturbations.append(random_part)
        if modes is not None:
            w = rng.standard_normal((n, modes.shape[-1]))
            common = error_scale * (w @ modes.reshape(-1, modes.shape[-1]).T).reshape(n, *shape, 4)
            perturbations = [random_part + common, random_part, common]
    grid = perturbed_tables(table, perturbations)
    nominal_kick = drawn_kicks(kick, np.zeros((n, len(SPREAD_COLUMNS))))
    kicks = drawn_kicks(kick, z_kick)
    zeros = np.zeros(n, dtype=int)
    both = np.arange(1, n + 1) if with_tables else zeros
    # One batch: every source together, the spread alone, the tables alone (and, with a
    # calibration's modes, each point's random error alone and the calibration alone). A
    # source that is the only one is not flown again: its flights are the total's.
    parts = [("total", kicks, both)]
    has_spread = not kick.spread.is_zero
    if has_spread and with_tables:
        parts.append(("spread", kicks, zeros))
        parts.append(("tables", nominal_kick, both))
    if with_tables:
        if modes is not None:
            parts.append(("random", nominal_kick, np.arange(n + 1, 2 * n + 1)))
            parts.append(("calibration", nominal_kick, np.arange(2 * n + 1, 3 * n + 1)))
    batch = KickArrays.concatenate(p[1] for p in parts)
    table_index = np.concatenate([p[2] for p in parts])
    outcome = fly_kicks(batch, grid, table=table_index, max_time_s=kick.simulation.max_time_s, workers=workers, scheduler=scheduler, progress=progress)
    pieces = {label: outcome.take(slice(k * n, (k + 1) * n)) for k, (label, _, _) in enumerate(parts)}
    if has_spread and not with_tables:
        pieces["spread"] = pieces["total"]
    if with_tables and not has_spread:
        pieces["tables"] = pieces["total"]
    spins = np.asarray(kick.sweep.spins_rev_s, dtype=float)
    m = int(settings.spin_study_samples)
    if spin_study and m > 0:
        study_rng = np.random.default_rng([seed, 1])
        z_spin = study_rng.standard_normal((m, len(SPREAD_COLUMNS)))
        study = [drawn_kicks(kick, z_spin, fixed={"spin_rev_s": s}) for s in spins]
        study_kicks = KickArrays.concatenate(study * 2)
        index = np.repeat([0, 1], spins.size * m)
        flown = fly_kicks(
            study_kicks, grid.with_and_without_side_force(), table=index, max_time_s=kick.simulation.max_time_s, workers=workers, scheduler=scheduler
        )
        lateral = np.where(flown.status == 0, flown.landing_y_m - study_kicks.y_m, np.nan)
        spin_lateral = lateral[: spins.size * m].reshape(spins.size, m)
        spin_no_cy = lateral[spins.size * m :].reshape(spins.size, m)
    else:
        spin_lateral = spin_no_cy = np.zeros((spins.size, 0))
    return DispersionResult(
        kicks,
        pieces["total"],
        pieces.get("spread"),
        pieces.get("tables"),
        pieces.get("random"),
        pieces.get("calibration"),
        spins,
        spin_lateral,
        spin_no_cy,
        n,
        seed,
        with_tables,
        float(error_scale),
    )


def _variance(outcome: BatchOutcome | None) -> np.ndarray:
    """Variances of the landing X and Y [m^2] (0 for a source that is absent)."""
    if outcome is None:
        return np.zeros(2)
    return np.diag(landing_statistics(outcome).cov_m2)


def dispersion_summary(name: str, result: DispersionResult) -> dict:
    """The ``<name>_dispersion.json`` document of interfaces.md, with the variance split."""
    stats = landing_statistics(result.total)
    total, spread, tables = _variance(result.total), _variance(result.spread_only), _variance(result.tables_only)
    random, calibration = _variance(result.random_only), _variance(result.calibration_only)
    both = spread + tables

    def share(part):
        s = float(both.sum())
        return float(f"{float(part.sum()) / s:.4g}") if s > 0 else 0.0

    def r(x, digits=4):
        return [r(v, digits) for v in x] if isinstance(x, (list, tuple, np.ndarray)) else round(float(x), digits)

    def g(x):  # variances span many decades: significant digits, not decimals
        return [g(v) for v in x] if isinstance(x, (list, tuple, np.ndarray)) else float(f"{float(x):.6g}")

    return {
        "name": name,
        "samples": result.samples,
        "landed": stats.n_landed,
        "seed": result.seed,
        "table_errors": result.table_errors,
        "landing_mean_m": r(stats.mean_m),
        "landing_std_m": r(np.sqrt(np.diag(stats.cov_m2))),
        "landing_cov_m2": r(stats.cov_m2, 6),
        "ellipse95_m": {k: round(v, 4) for k, v in stats.ellipse95.items()},
        "hang_time_mean_s": round(stats.hang_mean_s, 4),
        "hang_time_std_s": round(stats.hang_std_s, 5),
        "max_height_mean_m": round(stats.height_mean_m, 4),
        "max_height_std_m": round(stats.height_std_m, 5),
        "landing_variance_m2": {
            "total": g(total),
            "kick_spread_alone": g(spread),
            "tables_alone": g(tables),
            "components": ["landing_x", "landing_y"],
        },
        "landing_variance_share": {
            "kick_spread": share(spread),
            "tables": share(tables),
            "sum_of_parts_over_total": float(f"{float(both.sum() / total.sum()):.6g}") if total.sum() > 0 else None,
        },
        "table_errors_split": {
            "calibration_common_error": result.calibration_only is not None,
            "random_point_errors_variance_m2": g(random if result.random_only is not None else tables),
            "calibration_variance_m2": g(calibration),
            "note": "tables' share = each grid point's own random error (independent N(0, std_error)) plus, when the table carries "
            "calibration_modes, the fitted calibration's error common to every point; each also flown alone",
        },
    }


def dispersion_dataset(result: DispersionResult) -> xr.Dataset:
    """The ``<name>_dispersion.nc`` product: per sample the drawn values and the outcomes."""
    n = result.samples
    ds = xr.Dataset(coords={"sample": ("sample", np.arange(n, dtype=np.int32), {"long_name": "Monte Carlo sample"})})
    units = {"mps": "m s-1", "deg": "degree", "rev_s": "s-1"}
    for name, _, _ in SPREAD_COLUMNS:
        unit = next(u for suffix, u in units.items() if name.endswith(suffix))
        ds[name] = ("sample", getattr(result.kicks, name), {"long_name": f"drawn {name.rsplit('_', 1)[0].replace('_', ' ')}", "units": unit})
    outcome_variables(ds, result.kicks, result.total, "sample")
    ds["status"] = ("sample", result.total.status, status_attrs(STATUS_MEANINGS))
    for label, part in (
        ("kick_spread_alone", result.spread_only),
        ("tables_alone", result.tables_only),
        ("random_errors_alone", result.random_only),
        ("calibration_alone", result.calibration_only),
    ):
        if part is not None:
            ds[f"landing_x_m_{label}"] = ("sample", part.landing_x_m, {"long_name": f"X_E at landing, {label.replace('_', ' ')}", "units": "m"})
            ds[f"landing_y_m_{label}"] = ("sample", part.landing_y_m, {"long_name": f"Y_E at landing, {label.replace('_', ' ')}", "units": "m"})
    if result.spin_lateral.size:
        ds = ds.assign_coords(
            spin_rate=("spin_rate", result.spin_rates, {"long_name": "spin rate of the spin study", "units": "s-1", "comment": "revolutions per second"})
        )
        ds = ds.assign_coords(spin_sample=("spin_sample", np.arange(result.spin_lateral.shape[1], dtype=np.int32), {"long_name": "sample of the spin study"}))
        ds["spin_study_lateral_deviation_m"] = (
            ("spin_rate", "spin_sample"),
            result.spin_lateral,
            {"long_name": "lateral deviation at landing, the kick's spread at a fixed spin rate", "units": "m"},
        )
        ds["spin_study_lateral_deviation_no_side_force_m"] = (
            ("spin_rate", "spin_sample"),
            result.spin_lateral_no_cy,
            {"long_name": "the same draws with C_Y set to zero", "units": "m"},
        )
    ds.attrs.update({"samples": n, "seed": result.seed, "table_errors": int(result.table_errors), "table_error_scale": result.error_scale})
    return ds
